#include "facecap/tracker/init_spec.hpp"

namespace facecap::tracker {

std::string InitSpec::text() const {
    switch (kind) {
        case Kind::Auto: return "auto";
        case Kind::Mean: return "mean";
        case Kind::Gsa: return "gsa:" + gsa_file;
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
    return Unexpected{"'" + std::string(text) + "': expected auto, mean" + (landmarks_allowed ? ", landmarks" : "") +
                      " or gsa:FILE"};
}

}  // namespace facecap::tracker
