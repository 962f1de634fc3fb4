// GSA reader/writer: nine global values, then counted shape and animation values, %.9g float32.
#include "facecap/tracker/gsa.hpp"

#include <cstdio>
#include <fstream>
#include <sstream>

#include "facecap/tracker/error.hpp"
#include "facecap/tracker/internal/line_reader.hpp"

namespace facecap::tracker {
namespace {

constexpr int kMaxValues = 10000;

void append(std::string& out, float v) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.9g", static_cast<double>(v));
    out += buf;
}

std::vector<float> read_values(internal::LineReader& in, const std::string& kind) {
    const int n = in.expect_count(kind + " count", kMaxValues);
    std::vector<float> values;
    values.reserve(static_cast<std::size_t>(n));
    for (int i = 0; i < n; ++i) {
        internal::TextLine line = in.expect_line(kind + " " + std::to_string(i));
        in.expect_fields(line, 1, kind + " " + std::to_string(i));
        values.push_back(in.parse_float(line, 0, kind + " " + std::to_string(i)));
    }
    return values;
}

}  // namespace

Gsa parse_gsa(std::string_view text, const std::string& source) {
    internal::LineReader in(text, source);
    Gsa g;
    // The nine global values may be split over lines in any way; collect them field by field.
    float global[9];
    int have = 0;
    int first_line = 0;
    while (have < 9) {
        internal::TextLine line = in.expect_line("global motion (9 values)");
        if (first_line == 0) first_line = line.number;
        if (have + static_cast<int>(line.fields.size()) > 9)
            in.fail(line.number, "global motion: more than 9 values");
        for (std::size_t f = 0; f < line.fields.size(); ++f) {
            global[have] = in.parse_float(line, f, "global motion value " + std::to_string(have));
            ++have;
        }
    }
    g.tx = global[0], g.ty = global[1], g.tz = global[2];
    g.rx = global[3], g.ry = global[4], g.rz = global[5];
    g.zx = global[6], g.zy = global[7], g.zz = global[8];
    if (g.tz != 0.0f) in.fail(first_line, "global motion: tz must be 0 (weak perspective)");
    if (!(g.zx == g.zy && g.zy == g.zz)) in.fail(first_line, "global motion: zx, zy and zz must be equal");
    if (!(g.zx > 0.0f)) in.fail(first_line, "global motion: scale must be positive");
    g.shape = read_values(in, "shape parameter");
    g.animation = read_values(in, "animation parameter");
    if (auto extra = in.next_data()) in.fail(extra->number, "unexpected data after the animation parameters");
    if (!in.saw_comment("END OF FILE")) in.fail(0, "missing '# END OF FILE' marker (file truncated?)");
    return g;
}

Gsa read_gsa(const std::filesystem::path& path) {
    std::ifstream f(path, std::ios::binary);
    if (!f) throw InputError(path.string(), 0, "cannot open the GSA file");
    std::ostringstream ss;
    ss << f.rdbuf();
    return parse_gsa(ss.str(), path.string());
}

std::string format_gsa(const Gsa& g) {
    std::string out = "# GLOBAL MOTION:\n";
    const float rows[3][3] = {{g.tx, g.ty, g.tz}, {g.rx, g.ry, g.rz}, {g.zx, g.zy, g.zz}};
    for (const auto& row : rows) {
        for (int i = 0; i < 3; ++i) {
            if (i) out += ' ';
            append(out, row[i]);
        }
        out += '\n';
    }
    out += "# SHAPE PARAMETERS:\n" + std::to_string(g.shape.size()) + "\n";
    for (float v : g.shape) append(out, v), out += '\n';
    out += "# ANIMATION PARAMETERS:\n" + std::to_string(g.animation.size()) + "\n";
    for (float v : g.animation) append(out, v), out += '\n';
    out += "# END OF FILE\n";
    return out;
}

void write_gsa(const std::filesystem::path& path, const Gsa& gsa) {
    const std::string text = format_gsa(gsa);
    std::filesystem::path tmp = path;
    tmp += ".tmp";
    {
        std::ofstream f(tmp, std::ios::binary | std::ios::trunc);
        if (!f) throw InputError(path.string(), 0, "cannot create the GSA file");
        f.write(text.data(), static_cast<std::streamsize>(text.size()));
        if (!f) throw InputError(path.string(), 0, "write failed (disk full?)");
    }
    std::filesystem::rename(tmp, path);
}

}  // namespace facecap::tracker
