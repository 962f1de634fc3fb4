// `facecap eval`: scores a tracking output against the ground truth (points.yaml measure); JSON and SVG plots.
#include <cstdio>
#include <fstream>
#include <map>
#include <sstream>

#include "commands.hpp"
#include "facecap/tracker/error_measure.hpp"
#include "facecap/tracker/smoothing.hpp"
#include "outputs.hpp"
#include "sequence.hpp"

namespace facecap::tools {
namespace fs = std::filesystem;
namespace ft = facecap::tracker;

namespace {

struct Options {
    std::string sequence, track, json, svg, frames, list, markup;
};

std::vector<std::string> split(const std::string& line) {
    std::vector<std::string> f;
    std::string cur;
    std::stringstream ss(line);
    while (std::getline(ss, cur, ',')) f.push_back(cur);
    if (!line.empty() && line.back() == ',') f.emplace_back();
    return f;
}

// stem -> vertices (2 x N); rows with empty fields are absent (a failed frame).
std::map<std::string, Eigen::Matrix2Xd> read_vertices(const fs::path& path) {
    std::ifstream f(path);
    if (!f) throw std::runtime_error(path.string() + ": cannot open");
    std::string line;
    std::getline(f, line);
    const std::vector<std::string> header = split(line);
    if (header.empty() || header[0] != "image" || header.size() % 2 != 1)
        throw std::runtime_error(path.string() + ":1: expected the header image,v0x,v0y,...");
    const int n = static_cast<int>(header.size() - 1) / 2;
    std::map<std::string, Eigen::Matrix2Xd> out;
    int ln = 1;
    while (std::getline(f, line)) {
        ++ln;
        const auto fields = split(line);
        if (fields.empty()) continue;
        if (fields.size() != header.size())
            throw std::runtime_error(path.string() + ":" + std::to_string(ln) + ": " + std::to_string(fields.size()) +
                                     " fields, the header has " + std::to_string(header.size()));
        if (fields[1].empty()) continue;
        Eigen::Matrix2Xd v(2, n);
        for (int i = 0; i < n; ++i) {
            try {
                v(0, i) = std::stod(fields[static_cast<std::size_t>(1 + 2 * i)]);
                v(1, i) = std::stod(fields[static_cast<std::size_t>(2 + 2 * i)]);
            } catch (const std::exception&) {
                throw std::runtime_error(path.string() + ":" + std::to_string(ln) + ": vertex " + std::to_string(i) +
                                         " is not a number");
            }
        }
        out[fields[0]] = v;
    }
    return out;
}

void svg_plot(std::FILE* f, double x0, double y0, double w, double h, const std::string& title,
              const std::vector<std::vector<double>>& series, const std::vector<const char*>& colours) {
    double lo = 1e300, hi = -1e300;
    std::size_t n = 0;
    for (const auto& s : series) {
        n = std::max(n, s.size());
        for (double v : s) lo = std::min(lo, v), hi = std::max(hi, v);
    }
    if (!(hi > lo)) hi = lo + 1;
    std::fprintf(f, "<rect x='%g' y='%g' width='%g' height='%g' fill='none' stroke='#999'/>\n", x0, y0, w, h);
    std::fprintf(f, "<text x='%g' y='%g' font-size='12'>%s  [%.4g, %.4g]</text>\n", x0 + 4, y0 + 13, title.c_str(), lo, hi);
    for (std::size_t k = 0; k < series.size(); ++k) {
        std::fprintf(f, "<polyline fill='none' stroke='%s' stroke-width='1' points='", colours[k % colours.size()]);
        for (std::size_t i = 0; i < series[k].size(); ++i)
            std::fprintf(f, "%.1f,%.1f ", x0 + w * static_cast<double>(i) / std::max<std::size_t>(n - 1, 1),
                         y0 + h - h * (series[k][i] - lo) / (hi - lo));
        std::fprintf(f, "'/>\n");
    }
}

int run(const Options& o) {
    const Sequence seq = Sequence::open(o.sequence, o.frames.empty() ? FrameSelection{} : parse_frames(o.frames),
                                        o.list.empty() ? std::nullopt : std::optional<fs::path>(o.list));
    const auto verts = read_vertices(fs::path(o.track) / "vertices.csv");
    std::optional<ft::Markup> markup;
    if (!o.markup.empty()) markup = ft::parse_markup(o.markup);
    std::vector<ft::FrameScore> scores;
    std::vector<std::string> stems, missing;
    cv::Size size(720, 576);
    for (const auto& it : seq.items()) {
        if (!it.landmarks) continue;
        if (it.landmarks->extension() == ".asf") size = seq.load_image(it).size();
        const ft::Landmarks lm = seq.load_landmarks(it, markup, size);
        auto v = verts.find(it.stem);
        scores.push_back(ft::score_frame(v == verts.end() ? nullptr : &v->second, lm));
        stems.push_back(it.stem);
        if (v == verts.end()) missing.push_back(it.stem);
    }
    if (scores.empty()) throw std::runtime_error(o.sequence + ": no frame with ground truth in the selection");
    const ft::ErrorSummary s = ft::summarize(scores);
    std::FILE* j = open_for_write(o.json);
    std::fprintf(j, "{\n  \"frames\": %d,\n  \"missing\": %d,\n  \"mean\": %.6f,\n  \"median\": %.6f,\n  \"p90\": %.6f,\n"
                    "  \"max\": %.6f,\n  \"over05\": %d,\n  \"over08\": %d,\n  \"over10\": %d,\n  \"missing_frames\": [",
                 s.frames, s.missing, s.mean, s.median, s.p90, s.max, s.over05, s.over08, s.over10);
    for (std::size_t i = 0; i < missing.size(); ++i) std::fprintf(j, "%s\"%s\"", i ? ", " : "", missing[i].c_str());
    std::fprintf(j, "],\n  \"per_frame\": {");
    for (std::size_t i = 0; i < scores.size(); ++i)
        std::fprintf(j, "%s\"%s\": %s", i ? ", " : "", stems[i].c_str(),
                     scores[i].fitted ? std::to_string(scores[i].error).c_str() : "null");
    std::fprintf(j, "}\n}\n");
    std::fclose(j);
    std::printf("eval: %d frames, %d missing, mean %.4f median %.4f p90 %.4f max %.4f, over 0.05/0.08/0.10: %d/%d/%d\n", s.frames,
                s.missing, s.mean, s.median, s.p90, s.max, s.over05, s.over08, s.over10);

    if (!o.svg.empty()) {
        // Parameters before and after the offline moving average (thesis figures 5.2-5.4), and the error.
        std::ifstream pf(fs::path(o.track) / "params.csv");
        std::string line;
        std::getline(pf, line);
        const auto header = split(line);
        std::vector<Eigen::VectorXd> p;
        std::vector<bool> valid;
        const int first = 3, last = static_cast<int>(header.size()) - 2;  // rx .. last AU
        while (std::getline(pf, line)) {
            const auto f = split(line);
            Eigen::VectorXd v = Eigen::VectorXd::Zero(last - first);
            const bool ok = f.size() == header.size() && !f[3].empty();
            if (ok)
                for (int k = first; k < last; ++k) v[k - first] = std::stod(f[static_cast<std::size_t>(k)]);
            p.push_back(v);
            valid.push_back(ok && f[1] != "lost");
        }
        const auto sm = ft::smooth_offline(p, ft::default_spans(last - first), valid);
        const int plots = last - first + 1;
        std::FILE* g = open_for_write(o.svg);
        std::fprintf(g, "<svg xmlns='http://www.w3.org/2000/svg' width='900' height='%d' font-family='sans-serif'>\n",
                     plots * 110 + 10);
        for (int k = 0; k < last - first; ++k) {
            std::vector<double> raw, smooth;
            for (std::size_t i = 0; i < p.size(); ++i) raw.push_back(p[i][k]), smooth.push_back(sm[i][k]);
            svg_plot(g, 10, 10 + 110.0 * k, 880, 100, header[static_cast<std::size_t>(first + k)] + " (grey: tracked, red: moving average)",
                     {raw, smooth}, {"#aaa", "#c00"});
        }
        std::vector<double> err;
        for (const auto& sc : scores) err.push_back(sc.fitted ? sc.error : 0.0);
        svg_plot(g, 10, 10 + 110.0 * (plots - 1), 880, 100, "error (points.yaml measure)", {err}, {"#06c"});
        std::fprintf(g, "</svg>\n");
        std::fclose(g);
    }
    return s.missing == 0 ? 0 : 1;
}

}  // namespace

void register_eval(CLI::App& app, std::function<int()>& action) {
    auto o = std::make_shared<Options>();
    auto* c = app.add_subcommand("eval", "Score a tracking output against the ground truth");
    c->add_option("--sequence", o->sequence, "DIR with images/ and points/ (the ground truth)")->required();
    c->add_option("--track", o->track, "folder written by `facecap track`")->required();
    c->add_option("--json", o->json, "JSON summary to write")->required();
    c->add_option("--svg", o->svg, "SVG plots of the parameters and the error");
    c->add_option("--frames", o->frames, "START:STOP:STEP");
    c->add_option("--list", o->list, "file of stems");
    c->add_option("--markup", o->markup, "markup of the ground truth files");
    c->callback([o, &action] { action = [o] { return run(*o); }; });
}

}  // namespace facecap::tools
