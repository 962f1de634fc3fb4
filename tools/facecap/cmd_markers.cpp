// `facecap markers`: skin-texture virtual markers (thesis chapter 2) started on the first frame's ground
// truth, tracked through a sequence with one or all criteria; per-frame positions, error and drift.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <memory>
#include <stdexcept>

#include "commands.hpp"
#include "facecap/tracker/error_measure.hpp"
#include "facecap/tracker/markers.hpp"
#include "outputs.hpp"
#include "sequence.hpp"

namespace facecap::tools {
namespace fs = std::filesystem;
namespace ft = facecap::tracker;

namespace {

struct Options {
    std::string sequence, frames, criterion = "ncc", points = "all", update = "fixed", out;
    // Defaults: the library's (thesis sizes, see markers.hpp).
    int patch = ft::MarkerOptions{}.patch_size, search = ft::MarkerOptions{}.search_size,
        mi_bins = ft::MarkerOptions{}.mi_bins, profile_length = ft::MarkerOptions{}.profile_length,
        profile_learn = ft::MarkerOptions{}.profile_learn_frames;
    bool no_subpixel = false;
};

// One tracker configuration and everything measured for it.
struct Run {
    std::string name;
    ft::MarkerTracker tracker;
    std::FILE* points_csv = nullptr;
    std::FILE* error_csv = nullptr;
    std::vector<ft::FrameScore> scores;  // error per frame (as error_measure.hpp's summary wants it)
    std::vector<double> frame_index;     // position of the frame in the sequence (for the drift slope)
    std::vector<Eigen::Vector2d> previous;
    double track_seconds = 0;
    int tracked_frames = 0;
    int lost_at_end = 0;
    Run(std::string n, const ft::MarkerOptions& o) : name(std::move(n)), tracker(o) {}
    ~Run() {
        if (points_csv) std::fclose(points_csv);
        if (error_csv) std::fclose(error_csv);
    }
    Run(const Run&) = delete;
    Run& operator=(const Run&) = delete;
};

// Least-squares slope of y over x.
double slope(const std::vector<double>& x, const std::vector<double>& y) {
    const double n = static_cast<double>(x.size());
    if (x.size() < 2) return 0;
    double mx = 0, my = 0;
    for (std::size_t i = 0; i < x.size(); ++i) mx += x[i], my += y[i];
    mx /= n;
    my /= n;
    double sxy = 0, sxx = 0;
    for (std::size_t i = 0; i < x.size(); ++i)
        sxy += (x[i] - mx) * (y[i] - my), sxx += (x[i] - mx) * (x[i] - mx);
    return sxx > 0 ? sxy / sxx : 0;
}

int run(const Options& o) {
    const Sequence seq =
        Sequence::open(o.sequence, o.frames.empty() ? FrameSelection{} : parse_frames(o.frames));
    const FrameSelection sel = o.frames.empty() ? FrameSelection{} : parse_frames(o.frames);

    std::vector<ft::MarkerCriterion> criteria;
    if (o.criterion == "all") {
        criteria = {ft::MarkerCriterion::Ncc, ft::MarkerCriterion::MutualInfo, ft::MarkerCriterion::N4L1,
                    ft::MarkerCriterion::Profile};
    } else {
        const auto c = ft::parse_criterion(o.criterion);
        if (!c)
            throw std::invalid_argument("--criterion must be ncc, mi, n4l1, profile or all, got '" +
                                        o.criterion + "'");
        criteria = {*c};
    }
    std::vector<ft::TemplateUpdate> updates;
    if (o.update == "fixed" || o.update == "both") updates.push_back(ft::TemplateUpdate::Fixed);
    if (o.update == "every-frame" || o.update == "both") updates.push_back(ft::TemplateUpdate::EveryFrame);

    std::vector<std::unique_ptr<Run>> runs;
    for (auto c : criteria) {
        for (auto u : updates) {
            // The profile model has its own learning policy; the template update does not apply to it.
            if (c == ft::MarkerCriterion::Profile && u != updates.front()) continue;
            ft::MarkerOptions mo;
            mo.criterion = c;
            mo.update = u;
            mo.patch_size = o.patch;
            mo.search_size = o.search;
            mo.mi_bins = o.mi_bins;
            mo.profile_length = o.profile_length;
            mo.profile_learn_frames = o.profile_learn;
            mo.subpixel = !o.no_subpixel;
            std::string name = ft::criterion_name(c);
            if (c != ft::MarkerCriterion::Profile)
                name += u == ft::TemplateUpdate::Fixed ? "-fixed" : "-every-frame";
            runs.push_back(std::make_unique<Run>(name, mo));  // validates the options
        }
    }

    const auto& items = seq.items();
    const cv::Mat first = seq.load_image(items.front());
    const ft::Landmarks gt0 = seq.load_landmarks(items.front(), ft::Markup::Fgnet68, first.size());
    const std::vector<int> indices = ft::parse_point_subset(o.points, gt0.markup);
    std::vector<Eigen::Vector2d> start;
    for (int i : indices) start.push_back(gt0.points[static_cast<std::size_t>(i)]);

    fs::create_directories(o.out);
    for (auto& r : runs) {
        fs::create_directories(fs::path(o.out) / r->name);
        r->points_csv = open_for_write(fs::path(o.out) / r->name / "points.csv");
        r->error_csv = open_for_write(fs::path(o.out) / r->name / "error.csv");
        std::fprintf(r->points_csv, "frame,image");
        for (int i : indices) std::fprintf(r->points_csv, ",p%dx,p%dy,p%dlost", i, i, i);
        std::fputc('\n', r->points_csv);
        std::fprintf(r->error_csv,
                     "frame,image,error,max_point_error,step_error,lost,mean_confidence,track_ms\n");
        r->tracker.init(first, start);
        r->previous = start;
    }
    std::fprintf(stderr, "markers: %zu frames, %zu points (%s), %zu run(s)\n", items.size(), indices.size(),
                 o.points.c_str(), runs.size());

    std::vector<Eigen::Vector2d> previous_truth = start;
    double decode_seconds = 0;
    // Baseline: the markers left where they started (what tracking has to beat).
    std::vector<ft::FrameScore> static_scores;
    std::vector<double> static_index;
    for (std::size_t k = 0; k < items.size(); ++k) {
        const int frame_no = sel.start + static_cast<int>(k) * sel.step;
        const auto t0 = std::chrono::steady_clock::now();
        const cv::Mat img = k == 0 ? first : seq.load_image(items[k]);
        decode_seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        const ft::Landmarks gt = k == 0 ? gt0 : seq.load_landmarks(items[k], ft::Markup::Fgnet68, img.size());
        std::vector<Eigen::Vector2d> truth;
        for (int i : indices) truth.push_back(gt.points.at(static_cast<std::size_t>(i)));
        ft::FrameScore baseline;
        baseline.fitted = true;
        baseline.error = ft::marker_error(start, gt, indices).error;
        static_scores.push_back(baseline);
        static_index.push_back(frame_no);
        for (auto& r : runs) {
            double ms = 0;
            if (k > 0) {
                const auto a = std::chrono::steady_clock::now();
                r->tracker.track(img);
                const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - a).count();
                r->track_seconds += s;
                ++r->tracked_frames;
                ms = 1000 * s;
            }
            const auto& pts = r->tracker.points();
            const auto& st = r->tracker.status();
            const ft::MarkerFrameError e = ft::marker_error(pts, gt, indices);
            // Step error: this frame's marker motion against the ground truth's motion (registration error of
            // one step, before accumulation), over the markers still tracked.
            double step = 0, conf = 0;
            int live = 0, lost = 0;
            for (std::size_t i = 0; i < pts.size(); ++i) {
                if (st[i].lost) {
                    ++lost;
                    continue;
                }
                ++live;
                conf += st[i].confidence;
                step += ((pts[i] - r->previous[i]) - (truth[i] - previous_truth[i])).norm();
            }
            step = live ? step / live / e.interocular_px : 0;
            conf = live ? conf / live : 0;
            std::fprintf(r->points_csv, "%d,%s", frame_no, items[k].stem.c_str());
            for (std::size_t i = 0; i < pts.size(); ++i)
                std::fprintf(r->points_csv, ",%.3f,%.3f,%d", pts[i].x(), pts[i].y(), st[i].lost ? 1 : 0);
            std::fputc('\n', r->points_csv);
            std::fprintf(r->error_csv, "%d,%s,%.5f,%.5f,%.5f,%d,%.4f,%.3f\n", frame_no, items[k].stem.c_str(),
                         e.error, e.max_error, step, lost, conf, ms);
            ft::FrameScore fs_;
            fs_.fitted = true;
            fs_.error = e.error;
            fs_.interocular_px = e.interocular_px;
            r->scores.push_back(fs_);
            r->frame_index.push_back(frame_no);
            r->previous = pts;
            r->lost_at_end = lost;
        }
        previous_truth = truth;
    }

    // Summary: error statistics, error at frames 100/250/499 when selected, drift = slope of the error over
    // the frame index (per 100 frames), time per tracked frame.
    std::FILE* sum = open_for_write(fs::path(o.out) / "summary.csv");
    std::fprintf(sum,
                 "run,frames,points,mean,median,p90,max,e100,e250,e499,drift_per_100,lost,ms_per_frame\n");
    std::printf(
        "markers: %zu frames (%d..%d step %d), %zu points, patch %d search %d%s; mean JPEG decode %.2f ms\n",
        items.size(), sel.start, sel.start + static_cast<int>(items.size() - 1) * sel.step, sel.step,
        indices.size(), o.patch, o.search, o.no_subpixel ? ", no sub-pixel" : "",
        1000 * decode_seconds / static_cast<double>(items.size()));
    std::printf("%-18s %7s %7s %7s %7s %7s %7s %7s %9s %5s %8s\n", "run", "mean", "median", "p90", "max",
                "@100", "@250", "@499", "drift/100", "lost", "ms/frame");
    auto report = [&](const std::string& name, const std::vector<ft::FrameScore>& scores,
                      const std::vector<double>& index, int lost, double ms) {
        const ft::ErrorSummary s = ft::summarize(scores);
        auto at = [&](int f) -> double {
            for (std::size_t i = 0; i < index.size(); ++i)
                if (static_cast<int>(index[i]) == f) return scores[i].error;
            return NAN;
        };
        std::vector<double> y;
        for (const auto& sc : scores) y.push_back(sc.error);
        const double drift = 100 * slope(index, y);
        std::fprintf(sum, "%s,%d,%zu,%.5f,%.5f,%.5f,%.5f,%.5f,%.5f,%.5f,%.5f,%d,%.3f\n", name.c_str(),
                     s.frames, indices.size(), s.mean, s.median, s.p90, s.max, at(100), at(250), at(499),
                     drift, lost, ms);
        std::printf("%-18s %7.4f %7.4f %7.4f %7.4f %7.4f %7.4f %7.4f %9.4f %5d %8.2f\n", name.c_str(), s.mean,
                    s.median, s.p90, s.max, at(100), at(250), at(499), drift, lost, ms);
    };
    for (auto& r : runs)
        report(r->name, r->scores, r->frame_index, r->lost_at_end,
               r->tracked_frames ? 1000 * r->track_seconds / r->tracked_frames : 0);
    report("static", static_scores, static_index, 0, 0);
    std::fclose(sum);
    return 0;
}

}  // namespace

void register_markers(CLI::App& app, std::function<int()>& action) {
    auto o = std::make_shared<Options>();
    auto* c = app.add_subcommand("markers",
                                 "Track skin-texture virtual markers from the first frame's ground truth");
    c->add_option("--sequence", o->sequence, "DIR with images/ and points/ (.pts, fgnet68)")->required();
    c->add_option("--frames", o->frames, "START:STOP:STEP by position in the sorted stems (STOP exclusive)");
    c->add_option("--criterion", o->criterion, "ncc|mi|n4l1|profile|all")
        ->check(CLI::IsMember({"ncc", "mi", "n4l1", "profile", "all"}));
    c->add_option("--points", o->points, "all | scored | eye-corners | comma list of fgnet68 indices");
    c->add_option("--template", o->update, "reference patch: fixed (init frame), every-frame, or both")
        ->check(CLI::IsMember({"fixed", "every-frame", "both"}));
    c->add_option("--patch", o->patch, "patch side (odd)");
    c->add_option("--search", o->search, "search area side (odd, > patch)");
    c->add_option("--mi-bins", o->mi_bins, "mutual information: equal-population bins per patch");
    c->add_option("--profile-length", o->profile_length, "profile criterion: pixels per profile (odd)");
    c->add_option("--profile-learn", o->profile_learn,
                  "profile criterion: frames whose profiles form the model");
    c->add_flag("--no-subpixel", o->no_subpixel, "integer positions only");
    c->add_option("--out", o->out, "output folder")->required();
    c->callback([o, &action] { action = [o] { return run(*o); }; });
}

}  // namespace facecap::tools
