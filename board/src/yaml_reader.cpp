// Board files as plain YAML: yaml-cpp parses, this file resolves scalars as PyYAML's safe loader does,
// applies merge keys and refuses what a board file must not hold (duplicate keys, several documents).
#include "yaml_reader.hpp"

#include <yaml-cpp/eventhandler.h>
#include <yaml-cpp/yaml.h>

#include <cmath>
#include <fstream>
#include <limits>
#include <regex>
#include <sstream>

#include "facecap/board/config.hpp"

namespace facecap::board::internal {

YamlNode::YamlNode() = default;
YamlNode::YamlNode(const YamlNode&) = default;
YamlNode::YamlNode(YamlNode&&) noexcept = default;
YamlNode& YamlNode::operator=(const YamlNode&) = default;
YamlNode& YamlNode::operator=(YamlNode&&) noexcept = default;
YamlNode::~YamlNode() = default;

namespace {

constexpr std::uintmax_t kMaxFileBytes = 1 << 20;  // a board file is a few KiB
constexpr int kMaxDepth = 64;
constexpr std::size_t kMaxNodes = 10000;  // aliases expanded (a "billion laughs" file stops here)

const std::string kTagStr = "tag:yaml.org,2002:str";
const std::string kTagInt = "tag:yaml.org,2002:int";
const std::string kTagFloat = "tag:yaml.org,2002:float";
const std::string kTagBool = "tag:yaml.org,2002:bool";
const std::string kTagNull = "tag:yaml.org,2002:null";

// PyYAML's implicit resolvers (yaml/resolver.py), YAML 1.1.
const std::regex& bool_re() {
    static const std::regex r(
        "^(yes|Yes|YES|no|No|NO|true|True|TRUE|false|False|FALSE|on|On|ON|off|Off|OFF)$");
    return r;
}
const std::regex& int_re() {
    static const std::regex r(
        "^([-+]?0b[0-1_]+|[-+]?0[0-7_]+|[-+]?(0|[1-9][0-9_]*)|[-+]?0x[0-9a-fA-F_]+|"
        "[-+]?[1-9][0-9_]*(:[0-5]?[0-9])+)$");
    return r;
}
const std::regex& float_re() {
    static const std::regex r(
        "^([-+]?([0-9][0-9_]*)\\.[0-9_]*([eE][-+][0-9]+)?|\\.[0-9][0-9_]*([eE][-+][0-9]+)?|"
        "[-+]?[0-9][0-9_]*(:[0-5]?[0-9])+\\.[0-9_]*|[-+]?\\.(inf|Inf|INF)|\\.(nan|NaN|NAN))$");
    return r;
}
bool is_null_text(const std::string& s) {
    return s.empty() || s == "~" || s == "null" || s == "Null" || s == "NULL";
}

std::string without_underscores(const std::string& s) {
    std::string out;
    for (char c : s)
        if (c != '_') out += c;
    return out;
}

// Splits a leading sign off `v`; returns -1 or +1.
int take_sign(std::string& v) {
    int sign = 1;
    if (!v.empty() && (v[0] == '-' || v[0] == '+')) {
        sign = v[0] == '-' ? -1 : 1;
        v.erase(0, 1);
    }
    return sign;
}

// PyYAML's construct_yaml_int; nullopt when the digits do not fit 64 bits or are empty.
std::optional<std::int64_t> yaml11_int(const std::string& text) {
    std::string v = without_underscores(text);
    const int sign = take_sign(v);
    if (v.empty()) return std::nullopt;
    long double value = 0;
    auto digits = [&](const std::string& d, int base) {
        if (d.empty()) return false;
        for (char c : d) {
            const int x = std::isdigit(static_cast<unsigned char>(c))
                              ? c - '0'
                              : std::tolower(static_cast<unsigned char>(c)) - 'a' + 10;
            if (x < 0 || x >= base) return false;
            value = value * base + x;
        }
        return true;
    };
    bool ok = true;
    if (v == "0") {
        value = 0;
    } else if (v.rfind("0b", 0) == 0) {
        ok = digits(v.substr(2), 2);
    } else if (v.rfind("0x", 0) == 0) {
        ok = digits(v.substr(2), 16);
    } else if (v[0] == '0') {
        ok = digits(v, 8);
    } else if (v.find(':') != std::string::npos) {
        std::stringstream ss(v);
        std::string part;
        while (ok && std::getline(ss, part, ':')) {
            const long double before = value;
            value = 0;
            ok = digits(part, 10);
            value += before * 60;
        }
    } else {
        ok = digits(v, 10);
    }
    if (!ok || value > static_cast<long double>(std::numeric_limits<std::int64_t>::max()))
        return std::nullopt;
    return sign * static_cast<std::int64_t>(value);
}

// PyYAML's construct_yaml_float.
std::optional<double> yaml11_float(const std::string& text) {
    std::string v = without_underscores(text);
    for (auto& c : v) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    const int sign = take_sign(v);
    if (v == ".inf") return sign * std::numeric_limits<double>::infinity();
    if (v == ".nan") return std::numeric_limits<double>::quiet_NaN();
    double value = 0;
    std::stringstream ss(v);
    std::string part;
    bool sexagesimal = v.find(':') != std::string::npos;
    if (!sexagesimal) {
        char* end = nullptr;
        value = std::strtod(v.c_str(), &end);
        if (v.empty() || end != v.c_str() + v.size()) return std::nullopt;
        return sign * value;
    }
    while (std::getline(ss, part, ':')) {
        char* end = nullptr;
        const double d = std::strtod(part.c_str(), &end);
        if (part.empty() || end != part.c_str() + part.size()) return std::nullopt;
        value = value * 60 + d;
    }
    return sign * value;
}

struct Reader {
    std::string where;
    std::size_t nodes = 0;

    [[noreturn]] void fail(const YAML::Mark& m, const std::string& key, const std::string& problem) const {
        throw BoardError(where, m.is_null() ? 0 : m.line + 1, key, problem);
    }

    YamlScalar resolve(const YAML::Node& n, const std::string& key) const {
        YamlScalar s;
        if (n.IsNull()) return s;
        s.source = n.Scalar();
        const std::string& tag = n.Tag();
        const bool plain = tag == "?";
        auto as = [&](YamlScalar::Kind k) {
            s.kind = k;
            return s;
        };
        if (tag == kTagStr || tag == "!") return as(YamlScalar::Kind::text);
        if (!plain && tag != kTagInt && tag != kTagFloat && tag != kTagBool && tag != kTagNull)
            fail(n.Mark(), key, "the tag '" + tag + "' is not supported in a board file");
        if ((plain || tag == kTagNull) && is_null_text(s.source)) {
            s.source.clear();
            return as(YamlScalar::Kind::null);
        }
        if ((plain || tag == kTagBool) && std::regex_match(s.source, bool_re())) {
            const char c = s.source[0];
            s.boolean = c == 'y' || c == 'Y' || c == 't' || c == 'T' || s.source == "on" ||
                        s.source == "On" || s.source == "ON";
            return as(YamlScalar::Kind::boolean);
        }
        if ((plain || tag == kTagFloat) && std::regex_match(s.source, float_re())) {
            const auto v = yaml11_float(s.source);
            if (!v) fail(n.Mark(), key, "'" + s.source + "' is not a number");
            s.real = *v;
            return as(YamlScalar::Kind::real);
        }
        if ((plain || tag == kTagInt) && std::regex_match(s.source, int_re())) {
            const auto v = yaml11_int(s.source);
            if (!v) fail(n.Mark(), key, "'" + s.source + "' is not a 64-bit integer");
            s.integer = *v;
            return as(YamlScalar::Kind::integer);
        }
        if (!plain) fail(n.Mark(), key, "'" + s.source + "' does not match its tag " + tag);
        return as(YamlScalar::Kind::text);
    }

    YamlNode convert(const YAML::Node& n, const std::string& path, int depth) {
        if (++nodes > kMaxNodes)
            fail(n.Mark(), path, "more than " + std::to_string(kMaxNodes) + " values (aliases expanded)");
        if (depth > kMaxDepth)
            fail(n.Mark(), path, "nested more than " + std::to_string(kMaxDepth) + " levels deep");
        YamlNode out;
        out.line = n.Mark().is_null() ? 0 : n.Mark().line + 1;
        if (n.IsSequence()) {
            out.kind = YamlNode::Kind::list;
            for (const auto& item : n) out.items.push_back(convert(item, path, depth + 1));
        } else if (n.IsMap()) {
            out.kind = YamlNode::Kind::map;
            read_map(n, path, depth, out);
        } else {
            out.scalar = resolve(n, path);
        }
        return out;
    }

    static std::string join(const std::string& path, const std::string& key) {
        return path.empty() ? key : path + "." + key;
    }

    // Explicit keys first (each once), then the entries of merged maps (<<) that are not set yet, the
    // first merged map winning, as PyYAML's flatten_mapping orders them.
    void read_map(const YAML::Node& n, const std::string& path, int depth, YamlNode& out) {
        std::vector<YAML::Node> merges;
        for (auto it = n.begin(); it != n.end(); ++it) {
            const YAML::Node k = it->first;
            const YAML::Node value = it->second;
            if (!k.IsScalar() && !k.IsNull())
                fail(k.Mark(), path, "a key must be plain text, not a list or map");
            const std::string name = k.IsNull() ? "" : k.Scalar();
            if (name == "<<" && k.Tag() == "?") {
                merges.push_back(value);
                continue;
            }
            for (std::size_t i = 0; i < out.entries.size(); ++i)
                if (out.entries[i].first == name)
                    fail(k.Mark(), join(path, name),
                         "duplicate key (first at line " + std::to_string(out.key_lines[i]) +
                             "); each key may appear once");
            out.entries.emplace_back(name, convert(value, join(path, name), depth + 1));
            out.key_lines.push_back(k.Mark().line + 1);
        }
        for (const auto& m : merges) {
            std::vector<YAML::Node> maps;
            if (m.IsMap()) {
                maps.push_back(m);
            } else if (m.IsSequence()) {
                for (const auto& x : m) maps.push_back(x);
            }
            for (const auto& x : maps) {
                if (!x.IsMap()) fail(m.Mark(), join(path, "<<"), "a merge key needs a map or a list of maps");
                const YamlNode merged = convert(x, path, depth + 1);
                for (std::size_t i = 0; i < merged.entries.size(); ++i) {
                    bool present = false;
                    for (const auto& e : out.entries) present = present || e.first == merged.entries[i].first;
                    if (present) continue;
                    out.entries.push_back(merged.entries[i]);
                    out.key_lines.push_back(merged.key_lines[i]);
                }
            }
            if (maps.empty()) fail(m.Mark(), join(path, "<<"), "a merge key needs a map or a list of maps");
        }
    }
};

// Where each document of a stream starts (its first node). yaml-cpp 0.7's parser returns a null document
// without consuming the token at a stray ',' (LoadAll then loops, allocating until memory runs out:
// jbeder/yaml-cpp#1040, fixed in 0.8; found by fuzz_board), so a document whose node is where the previous
// one's was is that token: a parse error, and the end of the count.
struct DocumentStarts final : YAML::EventHandler {
    std::vector<YAML::Mark> starts;
    bool in_document = false;
    void node(const YAML::Mark& m) {
        if (in_document) starts.push_back(m);
        in_document = false;
    }
    void OnDocumentStart(const YAML::Mark&) override { in_document = true; }
    void OnDocumentEnd() override {}
    void OnNull(const YAML::Mark& m, YAML::anchor_t) override { node(m); }
    void OnAlias(const YAML::Mark& m, YAML::anchor_t) override { node(m); }
    void OnScalar(const YAML::Mark& m, const std::string&, YAML::anchor_t, const std::string&) override {
        node(m);
    }
    void OnSequenceStart(const YAML::Mark& m, const std::string&, YAML::anchor_t,
                         YAML::EmitterStyle::value) override {
        node(m);
    }
    void OnSequenceEnd() override {}
    void OnMapStart(const YAML::Mark& m, const std::string&, YAML::anchor_t,
                    YAML::EmitterStyle::value) override {
        node(m);
    }
    void OnMapEnd() override {}

    bool stuck() const { return starts.size() > 1 && starts.back().pos == starts[starts.size() - 2].pos; }
};

std::string column_of(const YAML::Mark& m) {
    return m.is_null() ? "" : " (column " + std::to_string(m.column + 1) + ")";
}

}  // namespace

YamlNode read_yaml_text(const std::string& input, const std::string& where) {
    std::string text = input;
    if (text.rfind("\xEF\xBB\xBF", 0) == 0) text.erase(0, 3);
    // OpenCV's "%YAML:1.0" is not a YAML directive; boards written for cv::FileStorage start with it.
    if (text.rfind("%YAML:", 0) == 0) text.erase(0, std::min(text.find('\n'), text.size()));
    Reader r{where};
    DocumentStarts docs;
    YAML::Node root;
    try {
        std::istringstream in(text);
        YAML::Parser parser(in);
        while (parser.HandleNextDocument(docs))
            if (docs.stuck())
                r.fail(docs.starts.back(), "",
                       "YAML parse error: unexpected token" + column_of(docs.starts.back()));
        if (docs.starts.size() == 1) root = YAML::Load(text);
    } catch (const YAML::Exception& e) {
        r.fail(e.mark, "", "YAML parse error: " + e.msg + column_of(e.mark));
    }
    if (docs.starts.empty()) throw BoardError(where, "", "is empty; a board file is a map of sections");
    if (docs.starts.size() > 1)
        r.fail(docs.starts[1], "",
               "holds " + std::to_string(docs.starts.size()) + " YAML documents; a board file is one");
    try {
        return r.convert(root, "", 0);
    } catch (const YAML::Exception& e) {
        r.fail(e.mark, "", "YAML error: " + e.msg);
    }
}

YamlNode read_yaml_file(const std::filesystem::path& file) {
    const std::string where = file.string();
    std::error_code ec;
    const auto size = std::filesystem::file_size(file, ec);
    if (!ec && size > kMaxFileBytes)
        throw BoardError(where, "", "is " + std::to_string(size) + " bytes; a board file is at most 1 MiB");
    std::ifstream in(file, std::ios::binary);
    if (!in) throw BoardError(where, "", "cannot open");
    std::stringstream ss;
    ss << in.rdbuf();
    return read_yaml_text(ss.str(), where);
}

}  // namespace facecap::board::internal
