// Board files as plain YAML (yaml-cpp), reduced to a small tree the key table walks (internal to board/).
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <utility>
#include <vector>

namespace facecap::board::internal {

// One scalar, resolved the way PyYAML's safe loader resolves it (YAML 1.1 implicit types for plain
// scalars: null, bool, int incl. 0x/0o/0b/octal/sexagesimal and '_', float with a '.' or .inf/.nan).
struct YamlScalar {
    enum class Kind { null, boolean, integer, real, text };
    Kind kind = Kind::null;
    std::string source;  // the scalar as written (quotes removed); "" for null
    bool boolean = false;
    std::int64_t integer = 0;
    double real = 0;
};

struct YamlNode {
    enum class Kind { scalar, list, map };
    Kind kind = Kind::scalar;
    int line = 0;  // 1-based line of the node in the file (0: unknown)
    YamlScalar scalar;
    std::vector<YamlNode> items;                            // list
    std::vector<std::pair<std::string, YamlNode>> entries;  // map: merge keys (<<) applied, keys unique
    std::vector<int> key_lines;                             // map: line of each entry's key

    // Out of line: `entries` holds pairs of this type, complete only after the class (clang insists).
    YamlNode();
    YamlNode(const YamlNode&);
    YamlNode(YamlNode&&) noexcept;
    YamlNode& operator=(const YamlNode&);
    YamlNode& operator=(YamlNode&&) noexcept;
    ~YamlNode();
};

// Reads one YAML document. A first line `%YAML:1.0` (OpenCV's header, in boards users already have) and a
// UTF-8 byte-order mark are accepted. Duplicate keys in a map, several documents, cyclic or exploding
// aliases and non-scalar keys are refused. Throws BoardError(file, line, key, problem).
YamlNode read_yaml_file(const std::filesystem::path& file);
YamlNode read_yaml_text(const std::string& text, const std::string& where);

}  // namespace facecap::board::internal
