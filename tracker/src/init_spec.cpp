#include "facecap/tracker/init_spec.hpp"

#include <string>
#include <utility>

namespace facecap::tracker {

std::string InitSpec::text() const {
    switch (kind) {
        case Kind::Auto: return "auto";
        case Kind::Mean: return "mean";
        case Kind::Gsa: return std::string("gsa:").append(gsa_file);
        case Kind::Landmarks: return "landmarks";
    }
    return "auto";
}

Expected<InitSpec> parse_init_spec(std::string_view text, bool landmarks_allowed) {
    InitSpec s;
    if (text == "auto") return s;
    if (text == "mean") {
        s.kind = InitSpec::Kind::Mean;
        return s;
    }
    if (landmarks_allowed && text == "landmarks") {
        s.kind = InitSpec::Kind::Landmarks;
        return s;
    }
    if (text.substr(0, 4) == "gsa:") {
        if (text.size() == 4) return Unexpected{"'gsa:' names no file: expected gsa:FILE"};
        s.kind = InitSpec::Kind::Gsa;
        s.gsa_file = std::string(text.substr(4));
        return s;
    }
    // Built by appends: GCC 12 at -O3 calls the chain of + an overlapping memcpy (-Werror=restrict false
    // positive; the release and aarch64 builds failed).
    std::string message = "'";
    message.append(text).append("': expected auto, mean").append(landmarks_allowed ? ", landmarks" : "");
    message.append(" or gsa:FILE");
    return Unexpected{std::move(message)};
}

}  // namespace facecap::tracker
