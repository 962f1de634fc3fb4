// ${VAR} expansion for board files.
#include "facecap/board/expand.hpp"

#include <cctype>
#include <cstdlib>
#include <stdexcept>

namespace facecap::board {

std::string expand_variables(std::string_view value, const VariableLookup& lookup) {
    std::string out;
    for (std::size_t i = 0; i < value.size(); ++i) {
        if (value[i] != '$') {
            out += value[i];
            continue;
        }
        if (i + 1 < value.size() && value[i + 1] == '$') {
            out += '$';
            ++i;
            continue;
        }
        if (i + 1 >= value.size() || value[i + 1] != '{')
            throw std::invalid_argument("'$' must start ${NAME} or be written $$ in '" + std::string(value) +
                                        "'");
        // The reference ends at the matching '}' (a default may itself hold ${...}).
        std::size_t end = i + 2;
        for (int depth = 1; end < value.size(); ++end) {
            if (value[end] == '{' && value[end - 1] == '$') ++depth;
            if (value[end] == '}' && --depth == 0) break;
        }
        if (end >= value.size())
            throw std::invalid_argument("unterminated ${ in '" + std::string(value) + "'");
        std::string_view name = value.substr(i + 2, end - i - 2);
        std::optional<std::string_view> fallback;
        if (const auto sep = name.find(":-"); sep != std::string_view::npos) {
            fallback = name.substr(sep + 2);
            name = name.substr(0, sep);
        }
        if (name.empty()) throw std::invalid_argument("empty ${} in '" + std::string(value) + "'");
        for (char c : name)
            if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '_'))
                throw std::invalid_argument("bad variable name '" + std::string(name) + "'");
        auto v = lookup(name);
        if ((!v || v->empty()) && fallback) v = expand_variables(*fallback, lookup);
        if (!v) throw std::invalid_argument("variable ${" + std::string(name) + "} is not set");
        out += *v;
        i = end;
    }
    return out;
}

VariableLookup environment_lookup() {
    return [](std::string_view name) -> std::optional<std::string> {
        const std::string key(name);
        if (const char* v = std::getenv(key.c_str()); v && *v) return std::string(v);
#ifdef FACECAP_DEFAULT_DATA
        if (key == "FACECAP_DATA") return std::string(FACECAP_DEFAULT_DATA);
#endif
        return std::nullopt;
    };
}

}  // namespace facecap::board
