// The YAML subset of manifest.yaml: emitter and a tolerant parser that stops at the first damaged line.
#include "facecap/session/internal/yaml_lite.hpp"

#include <charconv>
#include <cmath>
#include <cstdio>

#include "facecap/expected.hpp"

namespace facecap::session::internal {

YamlNode::YamlNode() = default;
YamlNode::YamlNode(const YamlNode&) = default;
YamlNode::YamlNode(YamlNode&&) noexcept = default;
YamlNode& YamlNode::operator=(const YamlNode&) = default;
YamlNode& YamlNode::operator=(YamlNode&&) noexcept = default;
YamlNode::~YamlNode() = default;

YamlNode YamlNode::str(std::string s) {
    YamlNode n;
    n.value = std::move(s);
    n.quoted = true;
    return n;
}

YamlNode YamlNode::plain(std::string s) {
    YamlNode n;
    n.value = std::move(s);
    return n;
}

YamlNode YamlNode::integer(std::int64_t v) {
    return plain(std::to_string(v));
}
YamlNode YamlNode::uinteger(std::uint64_t v) {
    return plain(std::to_string(v));
}

YamlNode YamlNode::real(double v) {
    if (!std::isfinite(v)) return plain("null");
    char buf[64];
    auto r = std::to_chars(buf, buf + sizeof buf, v);
    return plain(std::string(buf, r.ptr));
}

YamlNode YamlNode::new_map() {
    YamlNode n;
    n.kind = Kind::Map;
    return n;
}

YamlNode YamlNode::new_list(std::vector<std::string> items) {
    YamlNode n;
    n.kind = Kind::List;
    n.list = std::move(items);
    return n;
}

const YamlNode* YamlNode::find(std::string_view key) const {
    for (const auto& [k, v] : map)
        if (k == key) return &v;
    return nullptr;
}

YamlNode* YamlNode::find(std::string_view key) {
    for (auto& [k, v] : map)
        if (k == key) return &v;
    return nullptr;
}

YamlNode& YamlNode::set(std::string_view key, YamlNode v) {
    kind = Kind::Map;
    if (YamlNode* existing = find(key)) {
        *existing = std::move(v);
        return *existing;
    }
    map.emplace_back(std::string(key), std::move(v));
    return map.back().second;
}

void YamlNode::erase(std::string_view key) {
    for (auto it = map.begin(); it != map.end(); ++it)
        if (it->first == key) {
            map.erase(it);
            return;
        }
}

std::string YamlNode::get(std::string_view key, std::string fallback) const {
    const YamlNode* n = find(key);
    if (!n || n->kind != Kind::Scalar) return fallback;
    return n->value;
}

namespace {

// Length of the valid UTF-8 sequence starting at s[i], or 0 if it is not valid.
std::size_t utf8_length(std::string_view s, std::size_t i) {
    auto c = static_cast<unsigned char>(s[i]);
    std::size_t len = c < 0xC2 ? 0 : c < 0xE0 ? 2 : c < 0xF0 ? 3 : c < 0xF5 ? 4 : 0;
    if (len == 0 || i + len > s.size()) return 0;
    for (std::size_t k = 1; k < len; ++k)
        if ((static_cast<unsigned char>(s[i + k]) & 0xC0) != 0x80) return 0;
    return len;
}

bool plain_key(std::string_view k) {
    if (k.empty()) return false;
    for (char c : k) {
        bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_' ||
                  c == '-' || c == '.';
        if (!ok) return false;
    }
    return true;
}

void emit_map(std::string& out, const YamlNode& node, int indent) {
    for (const auto& [key, value] : node.map) {
        out.append(static_cast<std::size_t>(indent), ' ');
        out += plain_key(key) ? key : quote_string(key);
        out += ':';
        switch (value.kind) {
            case YamlNode::Kind::Scalar:
                out += ' ';
                out += value.quoted ? quote_string(value.value) : value.value;
                out += '\n';
                break;
            case YamlNode::Kind::List:
                out += " [";
                for (std::size_t i = 0; i < value.list.size(); ++i) {
                    if (i) out += ", ";
                    out += quote_string(value.list[i]);
                }
                out += "]\n";
                break;
            case YamlNode::Kind::Map:
                if (value.map.empty()) {
                    out += " {}\n";
                } else {
                    out += '\n';
                    emit_map(out, value, indent + 2);
                }
                break;
        }
    }
}

// Parses a double-quoted string at s[pos] (pos at the opening quote); advances pos past the closing one.
bool parse_quoted(std::string_view s, std::size_t& pos, std::string& out) {
    if (pos >= s.size() || s[pos] != '"') return false;
    ++pos;
    out.clear();
    while (pos < s.size()) {
        char c = s[pos++];
        if (c == '"') return true;
        if (c != '\\') {
            out += c;
            continue;
        }
        if (pos >= s.size()) return false;
        char e = s[pos++];
        switch (e) {
            case '"':
                out += '"';
                break;
            case '\\':
                out += '\\';
                break;
            case '/':
                out += '/';
                break;
            case 'n':
                out += '\n';
                break;
            case 't':
                out += '\t';
                break;
            case 'r':
                out += '\r';
                break;
            case 'b':
                out += '\b';
                break;
            case 'f':
                out += '\f';
                break;
            case 'u': {
                if (pos + 4 > s.size()) return false;
                unsigned v = 0;
                auto r = std::from_chars(s.data() + pos, s.data() + pos + 4, v, 16);
                if (r.ec != std::errc() || r.ptr != s.data() + pos + 4) return false;
                pos += 4;
                if (v < 0x80) {
                    out += static_cast<char>(v);
                } else if (v < 0x800) {
                    out += static_cast<char>(0xC0 | (v >> 6));
                    out += static_cast<char>(0x80 | (v & 0x3F));
                } else {
                    out += static_cast<char>(0xE0 | (v >> 12));
                    out += static_cast<char>(0x80 | ((v >> 6) & 0x3F));
                    out += static_cast<char>(0x80 | (v & 0x3F));
                }
                break;
            }
            default:
                return false;
        }
    }
    return false;
}

void skip_spaces(std::string_view s, std::size_t& pos) {
    while (pos < s.size() && s[pos] == ' ') ++pos;
}

std::string_view trim(std::string_view s) {
    while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
    while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r')) s.remove_suffix(1);
    return s;
}

}  // namespace

std::string quote_string(std::string_view s) {
    std::string out = "\"";
    for (std::size_t i = 0; i < s.size();) {
        auto c = static_cast<unsigned char>(s[i]);
        if (c >= 0x80) {
            std::size_t len = utf8_length(s, i);
            if (len == 0) {
                out += '?';  // not UTF-8: both YAML and JSON need valid Unicode
                ++i;
            } else {
                out.append(s.substr(i, len));
                i += len;
            }
            continue;
        }
        switch (c) {
            case '"':
                out += "\\\"";
                break;
            case '\\':
                out += "\\\\";
                break;
            case '\n':
                out += "\\n";
                break;
            case '\t':
                out += "\\t";
                break;
            case '\r':
                out += "\\r";
                break;
            default:
                if (c < 0x20 || c == 0x7F) {
                    char buf[8];
                    std::snprintf(buf, sizeof buf, "\\u%04x", c);
                    out += buf;
                } else {
                    out += static_cast<char>(c);
                }
        }
        ++i;
    }
    out += '"';
    return out;
}

std::string emit_yaml(const YamlNode& root) {
    std::string out;
    emit_map(out, root, 0);
    out += "# end\n";
    return out;
}

namespace {

// The key of an entry line from column `p` (quoted or plain) up to its ':'; `p` ends past the ':'.
Expected<std::string> parse_key(std::string_view line, std::size_t& p) {
    std::string key;
    if (p < line.size() && line[p] == '"') {
        if (!parse_quoted(line, p, key)) return Unexpected{"bad quoted key"};
        if (p >= line.size() || line[p] != ':') return Unexpected{"missing ':' after key"};
    } else {
        const std::size_t colon = line.find(':', p);
        if (colon == std::string_view::npos) return Unexpected{"missing ':'"};
        key = std::string(trim(line.substr(p, colon - p)));
        if (key.empty()) return Unexpected{"empty key"};
        p = colon;
    }
    ++p;  // past ':'
    return key;
}

// A flow list of quoted strings: [], ["a", "b"].
Expected<YamlNode> parse_list(std::string_view rest) {
    YamlNode value = YamlNode::new_list({});
    std::size_t q = 1;
    skip_spaces(rest, q);
    if (q < rest.size() && rest[q] == ']') {
        ++q;
    } else {
        for (;;) {
            std::string item;
            if (!parse_quoted(rest, q, item)) return Unexpected{"bad list item"};
            value.list.push_back(std::move(item));
            skip_spaces(rest, q);
            if (q < rest.size() && rest[q] == ',') {
                ++q;
                skip_spaces(rest, q);
                continue;
            }
            if (q < rest.size() && rest[q] == ']') {
                ++q;
                break;
            }
            return Unexpected{"unterminated list"};
        }
    }
    if (!trim(rest.substr(q)).empty()) return Unexpected{"text after a list"};
    return value;
}

// The value after "key: " (not empty: an empty rest opens a map, which the caller handles).
Expected<YamlNode> parse_value(std::string_view rest) {
    if (rest == "{}") return YamlNode::new_map();
    if (rest.front() == '"') {
        std::size_t q = 0;
        std::string s;
        if (!parse_quoted(rest, q, s)) return Unexpected{"bad quoted string"};
        if (!trim(rest.substr(q)).empty()) return Unexpected{"text after a quoted string"};
        return YamlNode::str(std::move(s));
    }
    if (rest.front() == '[') return parse_list(rest);
    return YamlNode::plain(std::string(rest));
}

}  // namespace

YamlParse parse_yaml(std::string_view text) {
    YamlParse result;
    result.root = YamlNode::new_map();
    struct Level {
        int indent;
        YamlNode* node;
    };
    std::vector<Level> stack{{0, &result.root}};
    int pending_child_indent = -1;  // a "key:" line opened a map: its entries must be this deep
    bool end_seen = false;
    std::size_t line_no = 0;
    std::size_t pos = 0;
    auto fail = [&](const std::string& what) {
        result.problem = "line " + std::to_string(line_no) + ": " + what;
        return result;
    };
    while (pos < text.size()) {
        ++line_no;
        std::size_t nl = text.find('\n', pos);
        if (nl == std::string_view::npos) return fail("unterminated last line (file cut short)");
        std::string_view line = text.substr(pos, nl - pos);
        pos = nl + 1;
        if (end_seen) return fail("text after the end marker");
        std::string_view body = trim(line);
        if (body.empty()) continue;
        if (body.front() == '#') {
            if (body == "# end") end_seen = true;
            continue;
        }
        int indent = 0;
        while (static_cast<std::size_t>(indent) < line.size() &&
               line[static_cast<std::size_t>(indent)] == ' ')
            ++indent;
        if (pending_child_indent >= 0 && indent == pending_child_indent) {
            // First entry of the map opened by the previous line.
            YamlNode& parent = stack.back().node->map.back().second;
            stack.push_back({indent, &parent});
        }
        pending_child_indent = -1;
        while (stack.size() > 1 && stack.back().indent > indent) stack.pop_back();
        if (stack.back().indent != indent) return fail("unexpected indentation");
        YamlNode& target = *stack.back().node;

        std::size_t p = static_cast<std::size_t>(indent);
        Expected<std::string> key = parse_key(line, p);
        if (!key) return fail(key.error());
        skip_spaces(line, p);
        const std::string_view rest = trim(line.substr(p));
        if (rest.empty()) {
            target.map.emplace_back(std::move(key).value(), YamlNode::new_map());
            pending_child_indent = indent + 2;
            continue;
        }
        Expected<YamlNode> value = parse_value(rest);
        if (!value) return fail(value.error());
        target.map.emplace_back(std::move(key).value(), std::move(value).value());
    }
    if (!end_seen) return fail("end marker '# end' missing (file cut short)");
    result.complete = true;
    return result;
}

}  // namespace facecap::session::internal
