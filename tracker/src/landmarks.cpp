// Landmark file readers and the semantic point table (encoded from ../shared/eval/points.yaml).
#include "facecap/tracker/landmarks.hpp"

#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>

#include "facecap/tracker/error.hpp"
#include "facecap/tracker/internal/line_reader.hpp"
#include "facecap/tracker/landmark_check.hpp"

namespace facecap::tracker {
namespace {

std::string slurp(const std::filesystem::path& path, const char* what) {
    std::ifstream f(path, std::ios::binary);
    if (!f) throw InputError(path.string(), 0, std::string("cannot open the ") + what);
    std::ostringstream ss;
    ss << f.rdbuf();
    return ss.str();
}

}  // namespace

std::optional<Markup> parse_markup(std::string_view name) {
    if (name == "fgnet68") return Markup::Fgnet68;
    if (name == "ibug68") return Markup::Ibug68;
    if (name == "imm58") return Markup::Imm58;
    return std::nullopt;
}

const char* markup_name(Markup m) {
    switch (m) {
        case Markup::Fgnet68: return "fgnet68";
        case Markup::Ibug68: return "ibug68";
        case Markup::Imm58: return "imm58";
    }
    return "?";
}

int markup_point_count(Markup m) { return m == Markup::Imm58 ? 58 : 68; }

Landmarks parse_pts(std::string_view text, const std::string& source, Markup markup) {
    internal::LineReader in(text, source);
    Landmarks lm;
    lm.markup = markup;
    int n = -1;
    internal::TextLine line = in.expect_line("the .pts header");
    // Header lines "key: value" until "{".
    while (!(line.fields.size() == 1 && line.fields[0] == "{")) {
        if (line.fields.size() == 2 && line.fields[0] == "n_points:") {
            n = in.parse_int(line, 1, "n_points");
            if (n <= 0 || n > 10000) in.fail(line.number, "n_points " + std::to_string(n) + " is out of range");
        } else if (!(line.fields.size() == 2 && line.fields[0] == "version:")) {
            in.fail(line.number, "expected 'version:', 'n_points:' or '{'");
        }
        line = in.expect_line("the .pts header");
    }
    if (n < 0) in.fail(line.number, "'{' before 'n_points:'");
    if (n != markup_point_count(markup))
        in.fail(0, "has " + std::to_string(n) + " points, the " + markup_name(markup) + " markup has " +
                       std::to_string(markup_point_count(markup)));
    for (int i = 0; i < n; ++i) {
        internal::TextLine p = in.expect_line("point " + std::to_string(i));
        in.expect_fields(p, 2, "point " + std::to_string(i));
        lm.points.emplace_back(in.parse_double(p, 0, "point x"), in.parse_double(p, 1, "point y"));
    }
    internal::TextLine close = in.expect_line("the closing '}'");
    if (!(close.fields.size() == 1 && close.fields[0] == "}"))
        in.fail(close.number, "expected '}' after " + std::to_string(n) + " points");
    if (auto extra = in.next_data()) in.fail(extra->number, "unexpected data after '}'");
    return lm;
}

Landmarks read_pts(const std::filesystem::path& path, Markup markup) {
    return parse_pts(slurp(path, "landmark file"), path.string(), markup);
}

void write_pts(const std::filesystem::path& path, const Landmarks& lm) {
    std::string out = "version: 1\nn_points: " + std::to_string(lm.points.size()) + "\n{\n";
    char buf[64];
    for (const auto& p : lm.points) {
        std::snprintf(buf, sizeof buf, "%.9g %.9g\n", p.x(), p.y());
        out += buf;
    }
    out += "}\n";
    std::filesystem::path tmp = path;
    tmp += ".tmp";
    {
        std::ofstream f(tmp, std::ios::binary | std::ios::trunc);
        if (!f) throw InputError(path.string(), 0, "cannot create the landmark file");
        f << out;
        if (!f) throw InputError(path.string(), 0, "write failed (disk full?)");
    }
    std::filesystem::rename(tmp, path);
}

Landmarks parse_asf(std::string_view text, const std::string& source, int w, int h) {
    internal::LineReader in(text, source);
    Landmarks lm;
    lm.markup = Markup::Imm58;
    const int n = in.expect_count("the point count", 10000);
    if (n != 58) in.fail(0, "has " + std::to_string(n) + " points, the imm58 markup has 58");
    for (int i = 0; i < n; ++i) {
        internal::TextLine p = in.expect_line("point " + std::to_string(i));
        // 7 fields, optionally followed by user fields (some IMM files carry three).
        if (p.fields.size() < 7 || p.fields.size() > 10)
            in.fail(p.number, "point " + std::to_string(i) + ": expected 7 to 10 fields, found " +
                                  std::to_string(p.fields.size()));
        const int idx = in.parse_int(p, 4, "point number");
        if (idx != i) in.fail(p.number, "point number " + std::to_string(idx) + ", expected " + std::to_string(i));
        const double x = in.parse_double(p, 2, "relative x"), y = in.parse_double(p, 3, "relative y");
        if (x < -0.5 || x > 1.5 || y < -0.5 || y > 1.5) in.fail(p.number, "relative coordinate far outside 0..1");
        lm.points.emplace_back(x * w, y * h);
    }
    internal::TextLine host = in.expect_line("the host image name");
    in.expect_fields(host, 1, "host image name");
    return lm;
}

void check_landmarks(const Landmarks& lm, const std::string& source, int w, int h) {
    Eigen::Vector2d mean = Eigen::Vector2d::Zero();
    for (std::size_t i = 0; i < lm.points.size(); ++i) {
        const Eigen::Vector2d& p = lm.points[i];
        if (!(p.x() >= -0.5 * w && p.x() <= 1.5 * w && p.y() >= -0.5 * h && p.y() <= 1.5 * h)) {
            char buf[160];
            std::snprintf(buf, sizeof buf, "point %zu (%.6g, %.6g) lies far outside the %dx%d image", i, p.x(),
                          p.y(), w, h);
            throw InputError(source, 0, buf);
        }
        mean += p;
    }
    if (lm.points.empty()) throw InputError(source, 0, "has no points");
    mean /= static_cast<double>(lm.points.size());
    double spread = 0;
    for (const auto& p : lm.points) spread += (p - mean).squaredNorm();
    if (std::sqrt(spread / static_cast<double>(lm.points.size())) < 1.0)
        throw InputError(source, 0, "the points are (nearly) coincident: no face size can be fitted");
}

Landmarks read_asf(const std::filesystem::path& path, int w, int h) {
    return parse_asf(slurp(path, "landmark file"), path.string(), w, h);
}

const std::vector<SemanticPoint>& semantic_points() {
    // name, fgnet68, ibug68, imm58, candide3 vertex/vertices, scored
    static const std::vector<SemanticPoint> table = {
        {"right_eye_outer", 27, 36, 21, {53}, true},
        {"right_eye_inner", 29, 39, 25, {56}, true},
        {"left_eye_inner", 34, 42, 17, {23}, true},
        {"left_eye_outer", 32, 45, 13, {20}, true},
        {"right_eye_centre", 31, -1, -1, {69, 70, 73, 74}, false},
        {"left_eye_centre", 36, -1, -1, {67, 68, 71, 72}, false},
        {"right_brow_outer", 21, 17, 38, {48}, true},
        {"right_brow_inner", 24, 21, 34, {50}, true},
        {"left_brow_inner", 18, 22, 29, {17}, true},
        {"left_brow_outer", 15, 26, 33, {15}, true},
        {"nose_tip", 67, 30, -1, {5}, true},
        {"nose_bottom_centre", 41, 33, 52, {6}, true},
        {"right_nostril", 46, -1, -1, {}, false},
        {"left_nostril", 47, -1, -1, {}, false},
        {"right_mouth_corner", 48, 48, 39, {64}, true},
        {"left_mouth_corner", 54, 54, 43, {31}, true},
        {"upper_lip_top", 51, 51, 41, {7}, true},
        {"lower_lip_bottom", 57, 57, 45, {8}, true},
        {"chin", 7, 8, 6, {10}, true},
    };
    return table;
}

int markup_index(const SemanticPoint& p, Markup m) {
    switch (m) {
        case Markup::Fgnet68: return p.fgnet68;
        case Markup::Ibug68: return p.ibug68;
        case Markup::Imm58: return p.imm58;
    }
    return -1;
}

}  // namespace facecap::tracker
