#include "facecap/tracker/model_name.hpp"

#include <string>

namespace facecap::tracker {

namespace {
bool is_alnum(char c) { return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9'); }

// The name as a message may quote it: at most 40 bytes, control bytes as '?'.
std::string quoted(std::string_view name) {
    std::string q = "'";
    for (char c : name.substr(0, 40)) q += static_cast<unsigned char>(c) < 32 ? '?' : c;
    return q + (name.size() > 40 ? "...'" : "'");
}
}  // namespace

Status check_model_name(std::string_view name) {
    if (name.empty()) return Unexpected{"the model name is empty"};
    if (name.size() > kMaxModelName)
        return Unexpected{"the model name " + quoted(name) + " is " + std::to_string(name.size()) +
                          " bytes, at most " + std::to_string(kMaxModelName)};
    if (!is_alnum(name.front()))
        return Unexpected{"the model name " + quoted(name) + " starts with '" +
                          (static_cast<unsigned char>(name.front()) < 32 ? std::string("?") : std::string(1, name.front())) +
                          "': it must start with a letter or digit (no path characters)"};
    for (char c : name)
        if (!is_alnum(c) && c != '_' && c != '-' && c != '.')
            return Unexpected{"the model name " + quoted(name) + " has the character '" +
                              (static_cast<unsigned char>(c) < 32 ? std::string("?") : std::string(1, c)) +
                              "'; allowed: letters, digits, _ - . (no path characters)"};
    return {};
}

}  // namespace facecap::tracker
