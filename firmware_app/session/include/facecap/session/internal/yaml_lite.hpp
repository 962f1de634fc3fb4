// The YAML subset of manifest.yaml: nested maps, double-quoted or plain scalars, flow lists of strings.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace facecap::session::internal {

struct YamlNode {
    enum class Kind { Scalar, Map, List };
    Kind kind = Kind::Scalar;
    std::string value;    // scalar text, unescaped
    bool quoted = false;  // emitted as a double-quoted string
    std::vector<std::pair<std::string, YamlNode>> map;
    std::vector<std::string> list;

    // Out of line: `map` holds pairs of this type, complete only after the class (clang insists).
    YamlNode();
    YamlNode(const YamlNode&);
    YamlNode(YamlNode&&) noexcept;
    YamlNode& operator=(const YamlNode&);
    YamlNode& operator=(YamlNode&&) noexcept;
    ~YamlNode();

    static YamlNode str(std::string s);
    static YamlNode plain(std::string s);  // numbers, words (open, closed, true)
    static YamlNode integer(std::int64_t v);
    static YamlNode uinteger(std::uint64_t v);
    static YamlNode real(double v);  // shortest round-trip text; null when not finite
    static YamlNode new_map();
    static YamlNode new_list(std::vector<std::string> items);

    const YamlNode* find(std::string_view key) const;
    YamlNode* find(std::string_view key);
    // Replaces the value of `key` or appends it; returns the stored node.
    YamlNode& set(std::string_view key, YamlNode v);
    void erase(std::string_view key);
    // Scalar text of `key`, or `fallback` when absent or not a scalar.
    std::string get(std::string_view key, std::string fallback = {}) const;
};

// Emits a root map as YAML, followed by the line "# end" that marks a complete file.
std::string emit_yaml(const YamlNode& root);

struct YamlParse {
    YamlNode root;          // everything parsed before the first problem
    bool complete = false;  // parsed to the end and the "# end" line was there
    std::string problem;    // first problem ("line N: ..."), empty when complete
};

// Parses text written by emit_yaml; never throws, stops at the first malformed or unterminated line.
YamlParse parse_yaml(std::string_view text);

// Double-quoted YAML/JSON string with escapes (\" \\ \n \t \r \u00XX).
std::string quote_string(std::string_view s);

}  // namespace facecap::session::internal
