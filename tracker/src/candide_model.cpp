// Reader for CANDIDE-3 .wfm files (J. Ahlberg's format: counted sections, '#' comments name the units).
#include "facecap/tracker/candide_model.hpp"

#include <cctype>
#include <fstream>
#include <set>
#include <sstream>

#include "facecap/tracker/internal/line_reader.hpp"

namespace facecap::tracker {
namespace {

constexpr int kMaxVertices = 100000;
constexpr int kMaxFaces = 200000;
constexpr int kMaxUnits = 10000;

std::string collapse_spaces(std::string_view s) {
    std::string out;
    bool space = false;
    for (char c : s) {
        if (c == ' ' || c == '\t') {
            space = !out.empty();
        } else {
            if (space) out += ' ';
            out += c;
            space = false;
        }
    }
    return out;
}

std::vector<DeformationUnit> read_units(internal::LineReader& in, int vertex_count, const std::string& kind) {
    const int n = in.expect_count(kind + " count", kMaxUnits);
    std::vector<DeformationUnit> units(static_cast<std::size_t>(n));
    std::set<std::string> keys;
    for (int u = 0; u < n; ++u) {
        const std::string what = kind + " " + std::to_string(u);
        internal::TextLine count_line = in.expect_line(what + " displacement count");
        auto& unit = units[static_cast<std::size_t>(u)];
        for (const auto& c : in.comments_before()) {
            if (!c.empty()) {
                unit.name = collapse_spaces(c);
                break;
            }
        }
        if (unit.name.empty()) unit.name = kind + " " + std::to_string(u);
        unit.key = unit_key_from_name(unit.name);
        if (!keys.insert(unit.key).second) in.fail(count_line.number, what + ": duplicate unit key '" + unit.key + "'");
        in.expect_fields(count_line, 1, what + " displacement count");
        const int m = in.parse_int(count_line, 0, what + " displacement count");
        if (m < 0 || m > vertex_count)
            in.fail(count_line.number, what + " displacement count " + std::to_string(m) + " is outside 0.." +
                                           std::to_string(vertex_count));
        std::set<int> seen;
        for (int k = 0; k < m; ++k) {
            internal::TextLine line = in.expect_line(what + " displacement " + std::to_string(k));
            in.expect_fields(line, 4, what + " displacement");
            const int v = in.parse_int(line, 0, what + " vertex index");
            if (v < 0 || v >= vertex_count)
                in.fail(line.number, what + ": vertex index " + std::to_string(v) + " is outside 0.." +
                                         std::to_string(vertex_count - 1));
            if (!seen.insert(v).second)
                in.fail(line.number, what + ": vertex " + std::to_string(v) + " displaced twice");
            Eigen::Vector3d d(in.parse_double(line, 1, what + " dx"), in.parse_double(line, 2, what + " dy"),
                              in.parse_double(line, 3, what + " dz"));
            unit.displacements.push_back({v, d});
        }
    }
    return units;
}

// Parameter sections after the units: a count, then "index value" lines. Their values are not used
// (tracking sets its own parameters) but they are validated so a damaged file is noticed.
void skip_parameter_section(internal::LineReader& in, const std::string& kind, int unit_count) {
    const int n = in.expect_count(kind + " count", kMaxUnits);
    for (int k = 0; k < n; ++k) {
        internal::TextLine line = in.expect_line(kind + " " + std::to_string(k));
        in.expect_fields(line, 2, kind);
        const int idx = in.parse_int(line, 0, kind + " index");
        if (idx < 0 || idx >= unit_count)
            in.fail(line.number, kind + ": unit index " + std::to_string(idx) + " is outside 0.." +
                                     std::to_string(unit_count - 1));
        in.parse_double(line, 1, kind + " value");
    }
}

}  // namespace

std::string unit_key_from_name(std::string_view name) {
    std::istringstream words{std::string(name)};
    std::string first, second, third;
    words >> first >> second >> third;
    if (first.rfind("AUV", 0) == 0 && first.size() > 3) return first;
    if (first == "FAP" && !second.empty() && !third.empty()) return "FAP" + second + "_" + third;
    std::string key;
    bool sep = false;
    for (char c : name) {
        if (std::isalnum(static_cast<unsigned char>(c))) {
            if (sep && !key.empty()) key += '_';
            key += c;
            sep = false;
        } else {
            sep = true;
        }
    }
    return key;
}

CandideModel CandideModel::load(const std::filesystem::path& path) {
    std::ifstream f(path, std::ios::binary);
    if (!f) throw InputError(path.string(), 0, "cannot open the model file");
    std::ostringstream ss;
    ss << f.rdbuf();
    if (f.bad()) throw InputError(path.string(), 0, "read error");
    return parse(ss.str(), path.string());
}

CandideModel CandideModel::parse(std::string_view text, const std::string& source) {
    internal::LineReader in(text, source);
    CandideModel model;

    const int nv = in.expect_count("vertex count", kMaxVertices);
    for (const auto& c : in.comments_before()) {
        if (c.rfind("Candide", 0) == 0) {
            model.version = c;
            break;
        }
    }
    if (nv < 3) in.fail(0, "the model has fewer than 3 vertices");
    model.vertices.reserve(static_cast<std::size_t>(nv));
    for (int i = 0; i < nv; ++i) {
        internal::TextLine line = in.expect_line("vertex " + std::to_string(i));
        in.expect_fields(line, 3, "vertex " + std::to_string(i));
        model.vertices.emplace_back(in.parse_double(line, 0, "vertex x"), in.parse_double(line, 1, "vertex y"),
                                    in.parse_double(line, 2, "vertex z"));
    }

    const int nf = in.expect_count("face count", kMaxFaces);
    model.faces.reserve(static_cast<std::size_t>(nf));
    for (int i = 0; i < nf; ++i) {
        const std::string what = "face " + std::to_string(i);
        internal::TextLine line = in.expect_line(what);
        in.expect_fields(line, 3, what);
        Triangle t{};
        for (int k = 0; k < 3; ++k) {
            t[static_cast<std::size_t>(k)] = in.parse_int(line, static_cast<std::size_t>(k), what + " vertex index");
            if (t[static_cast<std::size_t>(k)] < 0 || t[static_cast<std::size_t>(k)] >= nv)
                in.fail(line.number, what + ": vertex index " + std::to_string(t[static_cast<std::size_t>(k)]) +
                                         " is outside 0.." + std::to_string(nv - 1));
        }
        if (t[0] == t[1] || t[1] == t[2] || t[0] == t[2])
            in.fail(line.number, what + ": repeats a vertex");
        model.faces.push_back(t);
    }

    model.animation_units = read_units(in, nv, "animation unit");
    model.shape_units = read_units(in, nv, "shape unit");
    skip_parameter_section(in, "animation parameter", static_cast<int>(model.animation_units.size()));
    skip_parameter_section(in, "shape parameter", static_cast<int>(model.shape_units.size()));

    // Texture coordinates: a count then "u v" lines (empty in the distributed model).
    const int nt = in.expect_count("texture coordinate count", kMaxVertices);
    for (int k = 0; k < nt; ++k) {
        internal::TextLine line = in.expect_line("texture coordinate " + std::to_string(k));
        in.expect_fields(line, 2, "texture coordinate");
        in.parse_double(line, 0, "texture u");
        in.parse_double(line, 1, "texture v");
    }
    // Global motion: rotation, scale, translation rows of three; read to validate, identity in the model.
    for (int k = 0; k < 3; ++k) {
        internal::TextLine line = in.expect_line("global motion row " + std::to_string(k));
        in.expect_fields(line, 3, "global motion row");
        for (std::size_t c = 0; c < 3; ++c) in.parse_double(line, c, "global motion value");
    }
    if (auto extra = in.next_data())
        in.fail(extra->number, "unexpected data after the global motion section");
    // Every Ahlberg .wfm ends with this marker; without it the file was cut short.
    if (!in.saw_comment("END OF FILE")) in.fail(0, "missing '# END OF FILE' marker (file truncated?)");
    return model;
}

int CandideModel::animation_unit_index(std::string_view key) const {
    for (std::size_t i = 0; i < animation_units.size(); ++i)
        if (animation_units[i].key == key) return static_cast<int>(i);
    return -1;
}

int CandideModel::shape_unit_index(std::string_view key) const {
    for (std::size_t i = 0; i < shape_units.size(); ++i)
        if (shape_units[i].key == key) return static_cast<int>(i);
    return -1;
}

}  // namespace facecap::tracker
