// `facecap eval`: scores a tracking output (`facecap track`'s folder, or a session facecapd recorded) against
// the ground truth (points.yaml measure); JSON and SVG plots.
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iterator>
#include <map>
#include <set>
#include <sstream>

#include <nlohmann/json.hpp>

#include "commands.hpp"
#include "facecap/session/internal/yaml_lite.hpp"
#include "facecap/session/rows_file.hpp"
#include "facecap/tracker/bundle.hpp"
#include "facecap/tracker/error_measure.hpp"
#include "facecap/tracker/smoothing.hpp"
#include "outputs.hpp"
#include "session_input.hpp"
#include "sequence.hpp"
#include "track_plot.hpp"

namespace facecap::tools {
namespace fs = std::filesystem;
namespace ft = facecap::tracker;

namespace {

struct Options {
    std::string sequence, track, session, model, json, svg, frames, list, markup;
    double fps = 25;
};

using Vertices = std::map<std::string, Eigen::Matrix2Xd>;

// stem -> vertices (2 x N); rows with empty fields are absent (a failed frame).
std::map<std::string, Eigen::Matrix2Xd> read_vertices(const fs::path& path) {
    std::ifstream f(path);
    if (!f) throw std::runtime_error(path.string() + ": cannot open");
    std::string line;
    std::getline(f, line);
    const std::vector<std::string> header = split_csv(line);
    if (header.empty() || header[0] != "image" || header.size() % 2 != 1)
        throw std::runtime_error(path.string() + ":1: expected the header image,v0x,v0y,...");
    const int n = static_cast<int>(header.size() - 1) / 2;
    std::map<std::string, Eigen::Matrix2Xd> out;
    int ln = 1;
    while (std::getline(f, line)) {
        ++ln;
        const auto fields = split_csv(line);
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

std::string join(const std::vector<std::string>& v, const char* sep) {
    std::string s;
    for (const auto& x : v) s += (s.empty() ? "" : sep) + x;
    return s;
}

// A session's frames.csv as vertices per sequence stem. A row belongs to the sequence frame of its stem when
// every row's stem names a frame of the selection (the sim camera's file names), else to the selection's frame
// at the row's seq (a camera that plays the selected frames in order numbers them 0, 1, ...). Dropped and
// not-tracked rows have no fit (missing).
Vertices read_session_vertices(const Options& o, const Sequence& seq) {
    const fs::path rows_path = fs::path(o.session) / "frames.csv";
    session::RowsScan scan;
    const std::vector<session::FrameRow> rows = session::read_rows_file(rows_path, &scan);
    if (!scan.file_found) throw std::runtime_error(rows_path.string() + ": cannot open");
    if (!scan.header_ok) throw std::runtime_error(rows_path.string() + ":1: not a frames.csv header");
    if (scan.lines_dropped > 0)
        std::fprintf(stderr, "eval: %s: %llu damaged line(s) skipped\n", rows_path.c_str(),
                     static_cast<unsigned long long>(scan.lines_dropped));
    const tracker::ModelBundle b = session_bundle(o.session, o.model);
    std::vector<std::string> aus;
    for (int i : b.selection.indices()) aus.push_back(b.model.animation_units[static_cast<std::size_t>(i)].key);
    if (aus != scan.au_names)
        throw std::runtime_error(rows_path.string() + ": AU columns " + join(scan.au_names, ",") +
                                 " are not the bundle's " + join(aus, ",") + " (another model; give it with --model)");
    std::set<std::string> stems;
    for (const auto& it : seq.items()) stems.insert(it.stem);
    bool by_stem = !rows.empty();
    for (const auto& r : rows) by_stem = by_stem && stems.count(r.stem) > 0;
    std::printf("eval: %zu rows of %s matched to the sequence by %s\n", rows.size(), rows_path.c_str(),
                by_stem ? "stem" : "frame number (seq)");
    const tracker::ShapedModel shaped(b.model, b.base(), b.selection);
    Vertices out;
    std::size_t outside = 0;
    for (const auto& r : rows) {
        if (!by_stem && r.seq >= seq.items().size()) {
            ++outside;
            continue;
        }
        const std::string& stem = by_stem ? r.stem : seq.items()[r.seq].stem;
        if (out.count(stem))
            throw std::runtime_error(rows_path.string() + ": two rows for frame " + stem + " (seq " +
                                     std::to_string(r.seq) + ")");
        const auto state = r.state;
        if (state == session::FrameState::Dropped || state == session::FrameState::NotTracked || !std::isfinite(r.rx))
            continue;
        tracker::FaceParams p;
        p.pose.rx = r.rx;
        p.pose.ry = r.ry;
        p.pose.rz = r.rz;
        p.pose.scale = r.scale;
        p.pose.tx = r.tx;
        p.pose.ty = r.ty;
        p.alpha.assign(r.au.begin(), r.au.end());
        out[stem] = shaped.project(p);
    }
    if (outside > 0)
        std::fprintf(stderr, "eval: %zu row(s) with a seq past the selection's %zu frames are not scored\n", outside,
                     seq.items().size());
    return out;
}

// The summary, the stems without a fit and the per-frame error (null for a frame without one).
void write_json(const std::string& path, const ft::ErrorSummary& s, const std::vector<std::string>& stems,
                const std::vector<ft::FrameScore>& scores, const std::vector<std::string>& missing) {
    nlohmann::ordered_json j = {{"frames", s.frames}, {"missing", s.missing}, {"mean", s.mean},
                                {"median", s.median}, {"p90", s.p90},         {"max", s.max},
                                {"over05", s.over05}, {"over08", s.over08},   {"over10", s.over10},
                                {"missing_frames", missing}};
    nlohmann::ordered_json per_frame = nlohmann::ordered_json::object();
    for (std::size_t i = 0; i < scores.size(); ++i)
        per_frame[stems[i]] = scores[i].fitted ? nlohmann::ordered_json(scores[i].error) : nlohmann::ordered_json();
    j["per_frame"] = std::move(per_frame);
    const std::string text = j.dump(2) + "\n";
    std::FILE* f = open_for_write(path);
    const bool ok = std::fwrite(text.data(), 1, text.size(), f) == text.size();
    if (std::fclose(f) != 0 || !ok) throw std::runtime_error(path + ": write failed");
}

// Parameters before and after the offline moving average (thesis figures 5.2-5.4), residual, state, view and
// the error with the points.yaml thresholds, over time.
void write_eval_svg(const Options& o, const std::vector<std::string>& stems, const std::vector<ft::FrameScore>& scores) {
    const TrackTable t = read_track_table(fs::path(o.track) / "params.csv");
    const std::size_t n = t.stems.size(), dims = t.names.size();
    std::vector<Eigen::VectorXd> p(n, Eigen::VectorXd::Zero(static_cast<Eigen::Index>(dims)));
    std::vector<bool> valid(n);
    for (std::size_t i = 0; i < n; ++i) {
        valid[i] = std::isfinite(t.params[0][i]) && t.states[i] != "lost";
        for (std::size_t k = 0; k < dims && std::isfinite(t.params[0][i]); ++k)
            p[i][static_cast<Eigen::Index>(k)] = t.params[k][i];
    }
    const auto sm = ft::smooth_offline(p, ft::default_spans(static_cast<int>(dims)), valid);
    std::vector<std::vector<double>> smoothed(dims, std::vector<double>(n));
    for (std::size_t i = 0; i < n; ++i)
        for (std::size_t k = 0; k < dims; ++k)
            smoothed[k][i] = valid[i] ? sm[i][static_cast<Eigen::Index>(k)] : std::nan("");
    std::vector<PlotPanel> panels = track_panels(t, smoothed);
    std::map<std::string, double> error_of;
    for (std::size_t i = 0; i < stems.size(); ++i)
        if (scores[i].fitted) error_of[stems[i]] = scores[i].error;
    PlotPanel error{"error", "points.yaml measure, unit-less", {}, {{0.05, "0.05"}, {0.08, "0.08"}, {0.10, "0.10"}}, {}};
    std::vector<double> e;
    for (const auto& stem : t.stems) e.push_back(error_of.count(stem) ? error_of[stem] : std::nan(""));
    error.series.push_back({"", "#06c", e});
    panels.insert(panels.begin(), std::move(error));
    PlotLayout layout;
    layout.fps = o.fps;
    layout.title = "facecap eval: " + fs::path(o.track).filename().string();
    write_svg_plot(o.svg, layout, panels);
}

int run(const Options& o) {
    const Sequence seq = Sequence::open(o.sequence, o.frames.empty() ? FrameSelection{} : parse_frames(o.frames),
                                        o.list.empty() ? std::nullopt : std::optional<fs::path>(o.list));
    if (o.track.empty() == o.session.empty()) throw std::invalid_argument("give one of --track and --session");
    if (!o.session.empty() && !o.svg.empty()) throw std::invalid_argument("--svg needs --track");
    const Vertices verts = o.session.empty() ? read_vertices(fs::path(o.track) / "vertices.csv")
                                             : read_session_vertices(o, seq);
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
    write_json(o.json, s, stems, scores, missing);
    std::printf("eval: %d frames, %d missing, mean %.4f median %.4f p90 %.4f max %.4f, over 0.05/0.08/0.10: %d/%d/%d\n", s.frames,
                s.missing, s.mean, s.median, s.p90, s.max, s.over05, s.over08, s.over10);

    if (!o.svg.empty()) write_eval_svg(o, stems, scores);
    return s.missing == 0 ? 0 : 1;
}

}  // namespace

void register_eval(CLI::App& app, std::function<int()>& action) {
    auto o = std::make_shared<Options>();
    auto* c = app.add_subcommand("eval", "Score a tracking output against the ground truth");
    c->add_option("--sequence", o->sequence, "DIR with images/ and points/ (the ground truth)")->required();
    auto* track = c->add_option("--track", o->track, "folder written by `facecap track`");
    c->add_option("--session", o->session,
                  "session folder recorded by facecapd (frames.csv, scored with the bundle its manifest names)")
        ->excludes(track);
    c->add_option("--model", o->model, "with --session: the bundle, instead of the manifest's model");
    c->add_option("--json", o->json, "JSON summary to write")->required();
    c->add_option("--svg", o->svg, "SVG plots of the error, the parameters, residual, state and view over time");
    c->add_option("--fps", o->fps, "frame rate of the time axis (default 25, the Talking Face's)")->check(CLI::PositiveNumber);
    c->add_option("--frames", o->frames, "START:STOP:STEP");
    c->add_option("--list", o->list, "file of stems");
    c->add_option("--markup", o->markup, "markup of the ground truth files");
    c->callback([o, &action] { action = [o] { return run(*o); }; });
}

}  // namespace facecap::tools
