// `facecap track`: runs the tracker over a recorded sequence; writes vertices.csv, params.csv and GSA files.
#include <chrono>
#include <cstdio>

#include "commands.hpp"
#include "facecap/hal/image_io.hpp"
#include "facecap/tracker/adapt.hpp"
#include "facecap/tracker/bundle.hpp"
#include "facecap/tracker/gsa.hpp"
#include "facecap/tracker/smoothing.hpp"
#include "facecap/tracker/tracker.hpp"
#include "outputs.hpp"
#include "sequence.hpp"

namespace facecap::tools {
namespace fs = std::filesystem;
namespace ft = facecap::tracker;

namespace {

struct Options {
    std::string sequence, model, out, frames, list, init = "landmarks", smooth = "none", kind = "fixed", markup;
    bool gsa = false;
    std::vector<double> camera;  // fx, fy, cx, cy: pinhole tracking mode (docs/tracker.md)
    double head_mm = 90;
    double au_limit = 0;  // TrackerConfig::au_limit
};

struct Row {
    std::string stem;
    bool fitted = false;
    ft::TrackResult result;
};

ft::FaceParams initial_params(const Options& o, const ft::ModelBundle& b, const Sequence& seq, ft::Tracker& tracker,
                              const cv::Mat& first) {
    const auto& item = seq.items().front();
    if (o.init.rfind("gsa:", 0) == 0) {
        const std::string path = o.init.substr(4);
        ft::Pose pose;
        std::vector<double> sigma, alpha;
        ft::from_gsa(b.model, ft::read_gsa(path), path, pose, sigma, alpha);
        return {pose, ft::select_alpha(b.selection, alpha)};
    }
    if (o.init == "landmarks") {
        std::optional<ft::Markup> markup;
        if (!o.markup.empty()) markup = ft::parse_markup(o.markup);
        const ft::Landmarks lm = seq.load_landmarks(item, markup, first.size());
        ft::AdaptOptions opt;
        opt.aus = b.selection;
        const ft::ImageFit f = ft::fit_image(b.model, b.shape, lm, opt);
        return {f.pose, f.alpha};
    }
    if (o.init == "auto") {
        // No landmarks: the tracker's own multi-start search.
        const ft::TrackResult best = tracker.acquire(first);
        std::fprintf(stderr, "track: automatic start, quality %.2f\n", best.relative);
        return best.params;
    }
    throw std::invalid_argument("--init must be gsa:FILE, landmarks or auto");
}

int run(const Options& o) {
    const ft::ModelBundle b = ft::load_bundle(o.model);
    const Sequence seq = Sequence::open(o.sequence, o.frames.empty() ? FrameSelection{} : parse_frames(o.frames),
                                        o.list.empty() ? std::nullopt : std::optional<fs::path>(o.list));
    const ft::TrackerKind kind = o.kind == "float" ? ft::TrackerKind::Float : ft::TrackerKind::Fixed;
    ft::TrackerConfig config;
    if (!o.camera.empty()) config.camera = ft::PinholeCamera{o.camera[0], o.camera[1], o.camera[2], o.camera[3]};
    config.head_mm_per_unit = o.head_mm;
    config.au_limit = o.au_limit;
    auto tracker = ft::make_tracker(b, kind, config);
    fs::create_directories(o.out);
    if (o.gsa) fs::create_directories(fs::path(o.out) / "gsa");

    std::vector<Row> rows;
    bool started = false;
    double track_seconds = 0;
    int tracked = 0;
    for (const auto& item : seq.items()) {
        Row row;
        row.stem = item.stem;
        cv::Mat frame;
        try {
            frame = seq.load_image(item);
        } catch (const hal::ImageError& e) {
            std::fprintf(stderr, "track: %s: %s: frame skipped\n", item.stem.c_str(), e.what());
            rows.push_back(row);
            continue;
        }
        if (!started) {
            tracker->reset(initial_params(o, b, seq, *tracker, frame));
            started = true;
        }
        const auto t0 = std::chrono::steady_clock::now();
        row.result = tracker->track(frame);
        track_seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        ++tracked;
        row.fitted = true;
        rows.push_back(row);
    }

    // Post-processing.
    const int dims = ft::FaceParams::kPoseDims + b.selection.size();
    std::vector<Eigen::VectorXd> p;
    std::vector<bool> valid;
    for (const auto& r : rows) {
        p.push_back(r.fitted ? r.result.params.to_vector() : Eigen::VectorXd::Zero(dims));
        valid.push_back(r.fitted && r.result.state != ft::TrackState::Lost);
    }
    if (o.smooth == "offline") {
        p = ft::smooth_offline(p, ft::default_spans(dims), valid);
    } else if (o.smooth == "live") {
        ft::LiveSmoother ls(ft::default_spans(dims));
        for (std::size_t i = 0; i < p.size(); ++i)
            if (valid[i]) p[i] = ls.push(p[i]);
    }

    ft::ShapedModel shaped(b.model, b.base(), b.selection);
    if (config.camera) shaped.set_camera(*config.camera);  // vertices as the tracker projects them
    VerticesCsv vcsv(fs::path(o.out) / "vertices.csv", b.model.vertex_count());
    std::FILE* pc = open_for_write(fs::path(o.out) / "params.csv");
    std::fprintf(pc, "image,state,view,rx,ry,rz,scale,tx,ty");
    for (int i : b.selection.indices()) std::fprintf(pc, ",%s", b.model.animation_units[static_cast<std::size_t>(i)].key.c_str());
    std::fprintf(pc, ",residual,iterations\n");
    for (std::size_t i = 0; i < rows.size(); ++i) {
        const Row& r = rows[i];
        if (!r.fitted) {
            vcsv.row(r.stem, nullptr);
            std::fprintf(pc, "%s,error,,,,,,,", r.stem.c_str());
            for (int k = 0; k < b.selection.size(); ++k) std::fputc(',', pc);
            std::fprintf(pc, ",,\n");
            continue;
        }
        const ft::FaceParams fp = ft::FaceParams::from_vector(p[i]);
        const Eigen::Matrix2Xd v = shaped.project(fp);
        vcsv.row(r.stem, &v);
        std::fprintf(pc, "%s,%s,%d,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f", r.stem.c_str(), ft::to_string(r.result.state), r.result.view,
                     fp.pose.rx, fp.pose.ry, fp.pose.rz, fp.pose.scale, fp.pose.tx, fp.pose.ty);
        for (double a : fp.alpha) std::fprintf(pc, ",%.6f", a);
        std::fprintf(pc, ",%.9g,%d\n", r.result.residual, r.result.iterations);
        if (o.gsa)
            ft::write_gsa(fs::path(o.out) / "gsa" / (r.stem + ".gsa"),
                          ft::to_gsa(b.model, fp.pose, b.shape.sigma, ft::expand_alpha(b.model, b.selection, fp.alpha)));
    }
    std::fclose(pc);
    std::printf("track: %d frames (%zu skipped), %s tracker, %.1f frames/s (%.3f ms per frame, tracking only)\n", tracked,
                rows.size() - static_cast<std::size_t>(tracked), ft::to_string(kind), tracked / std::max(track_seconds, 1e-9),
                1000 * track_seconds / std::max(tracked, 1));
    return 0;
}

}  // namespace

void register_track(CLI::App& app, std::function<int()>& action) {
    auto o = std::make_shared<Options>();
    auto* c = app.add_subcommand("track", "Track a recorded sequence with a model bundle");
    c->add_option("--sequence", o->sequence, "DIR (images/ + points/, or flat) or a .y4m file")->required();
    c->add_option("--model", o->model, "model bundle (.fcm)")->required();
    c->add_option("--out", o->out, "output folder")->required();
    c->add_option("--frames", o->frames, "START:STOP:STEP by position in the sorted stems (STOP exclusive)");
    c->add_option("--list", o->list, "file of stems, one per line");
    c->add_option("--init", o->init, "gsa:FILE | landmarks (fit to the first frame's landmark file) | auto");
    c->add_option("--markup", o->markup, "markup of the landmark file for --init landmarks");
    c->add_option("--smooth", o->smooth, "none | offline | live")->check(CLI::IsMember({"none", "offline", "live"}));
    c->add_option("--kind", o->kind, "fixed (product path) | float (reference)")->check(CLI::IsMember({"fixed", "float"}));
    c->add_flag("--gsa", o->gsa, "also write OUT/gsa/<stem>.gsa");
    c->add_option("--camera", o->camera, "fx,fy,cx,cy: track with the pinhole projection of these intrinsics (px)")
        ->delimiter(',')
        ->expected(4);
    c->add_option("--head-mm", o->head_mm, "with --camera: the model's size in mm per CANDIDE unit (default 90)")
        ->check(CLI::PositiveNumber);
    c->add_option("--au-limit", o->au_limit,
                  "> 0: keep every AU within +-this during each fit, e.g. the training fits' largest |AU| "
                  "(default 0: no limit; docs/tracker.md)")
        ->check(CLI::NonNegativeNumber);
    c->callback([o, &action] { action = [o] { return run(*o); }; });
}

}  // namespace facecap::tools
