// A JSON string literal (quotes, backslash and control characters escaped) appended to a text; for
// summary.json's transport names and the packet schema.
#pragma once

#include <cstdio>
#include <string>
#include <string_view>

namespace facecap::downstream::internal {

inline void append_json_string(std::string& out, std::string_view s) {
    out += '"';
    for (char c : s) {
        if (c == '"' || c == '\\') {
            out += '\\';
            out += c;
        } else if (static_cast<unsigned char>(c) < 0x20) {
            char buffer[8];
            std::snprintf(buffer, sizeof buffer, "\\u%04x", static_cast<unsigned>(c));
            out += buffer;
        } else {
            out += c;
        }
    }
    out += '"';
}

}  // namespace facecap::downstream::internal
