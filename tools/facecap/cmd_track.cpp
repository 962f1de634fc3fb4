// `facecap track`: runs the tracker over a recorded sequence; writes vertices.csv, params.csv and GSA files.
#include <chrono>
#include <cstdio>
#include <optional>

#include "commands.hpp"
#include "facecap/hal/image_io.hpp"
#include "facecap/tracker/adapt.hpp"
#include "facecap/tracker/bundle.hpp"
#include "facecap/tracker/gsa.hpp"
#include "facecap/tracker/init_spec.hpp"
#include "facecap/tracker/smoothing.hpp"
#include "facecap/tracker/tracker.hpp"
#include "outputs.hpp"
#include "progress.hpp"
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

ft::FaceParams initial_params(const Options& o, const ft::InitSpec& init, const ft::ModelBundle& b,
                              const Sequence& seq, ft::Tracker& tracker, const cv::Mat& first) {
    using Kind = ft::InitSpec::Kind;
    const auto& item = seq.items().front();
    if (init.kind == Kind::Gsa)
        return ft::face_params_from_gsa(b.model, b.selection, ft::read_gsa(init.gsa_file), init.gsa_file);
    if (init.kind == Kind::Mean) return b.mean_params;
    if (init.kind == Kind::Landmarks) {
        std::optional<ft::Markup> markup;
        if (!o.markup.empty()) markup = ft::parse_markup(o.markup);
        const ft::Landmarks lm = seq.load_landmarks(item, markup, first.size());
        ft::AdaptOptions opt;
        opt.aus = b.selection;
        const ft::ImageFit f = ft::fit_image(b.model, b.shape, lm, opt);
        return {f.pose, f.alpha};
    }
    // Auto, no landmarks: the tracker's own multi-start search.
    const ft::TrackResult best = tracker.acquire(first);
    std::fprintf(stderr, "track: automatic start, quality %.2f\n", best.relative);
    return best.params;
}

// vertices.csv, params.csv and the GSA files, a row at a time and flushed, so an interrupted run keeps its rows.
class TrackOutputs {
public:
    TrackOutputs(const Options& o, const ft::ModelBundle& b, const std::optional<ft::PinholeCamera>& camera)
        : o_(o), b_(b), shaped_(b.model, b.base(), b.selection),
          vcsv_(fs::path(o.out) / "vertices.csv", b.model.vertex_count()),
          pc_(open_for_write(fs::path(o.out) / "params.csv")) {
        if (camera) shaped_.set_camera(*camera);  // vertices as the tracker projects them
        std::fprintf(pc_, "image,state,view,rx,ry,rz,scale,tx,ty");
        for (int i : b.selection.indices())
            std::fprintf(pc_, ",%s", b.model.animation_units[static_cast<std::size_t>(i)].key.c_str());
        std::fprintf(pc_, ",residual,iterations\n");
        std::fflush(pc_);
    }
    ~TrackOutputs() { std::fclose(pc_); }
    TrackOutputs(const TrackOutputs&) = delete;
    TrackOutputs& operator=(const TrackOutputs&) = delete;

    // A frame; `p` is its (possibly smoothed) parameter vector when fitted.
    void write(const Row& r, const Eigen::VectorXd& p) {
        if (!r.fitted) {
            vcsv_.row(r.stem, nullptr);
            std::fprintf(pc_, "%s,error,,,,,,,", r.stem.c_str());
            for (int k = 0; k < b_.selection.size(); ++k) std::fputc(',', pc_);
            std::fprintf(pc_, ",,\n");
        } else {
            const ft::FaceParams fp = ft::FaceParams::from_vector(p);
            const Eigen::Matrix2Xd v = shaped_.project(fp);
            vcsv_.row(r.stem, &v);
            std::fprintf(pc_, "%s,%s,%d,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f", r.stem.c_str(), ft::to_string(r.result.state),
                         r.result.view, fp.pose.rx, fp.pose.ry, fp.pose.rz, fp.pose.scale, fp.pose.tx, fp.pose.ty);
            for (double a : fp.alpha) std::fprintf(pc_, ",%.6f", a);
            std::fprintf(pc_, ",%.9g,%d\n", r.result.residual, r.result.iterations);
            if (o_.gsa)
                ft::write_gsa(fs::path(o_.out) / "gsa" / (r.stem + ".gsa"),
                              ft::to_gsa(b_.model, fp.pose, b_.shape.sigma,
                                         ft::expand_alpha(b_.model, b_.selection, fp.alpha)));
        }
        vcsv_.flush();
        if (std::fflush(pc_) != 0) throw std::runtime_error(o_.out + "/params.csv: write failed (disk full?)");
    }

private:
    const Options& o_;
    const ft::ModelBundle& b_;
    ft::ShapedModel shaped_;
    VerticesCsv vcsv_;
    std::FILE* pc_;
};

Eigen::VectorXd row_vector(const Row& r, int dims) {
    return r.fitted ? r.result.params.to_vector() : Eigen::VectorXd::Zero(dims);
}

bool row_valid(const Row& r) { return r.fitted && r.result.state != ft::TrackState::Lost; }

int run(const Options& o) {
    const auto init = ft::parse_init_spec(o.init, true);  // checked by the option already
    if (!init) throw std::invalid_argument("--init " + init.error());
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

    // Rows are written as they are tracked, except with --smooth offline (a centred average needs them all).
    const int dims = ft::FaceParams::kPoseDims + b.selection.size();
    const bool offline = o.smooth == "offline";
    std::optional<ft::LiveSmoother> live;
    if (o.smooth == "live") live.emplace(ft::default_spans(dims));
    TrackOutputs out(o, b, config.camera);
    std::vector<Row> rows;  // kept for --smooth offline only
    bool started = false;
    double track_seconds = 0;
    int tracked = 0, skipped = 0;
    Progress progress("track", "frames", seq.items().size(), Progress::stderr_is_tty());
    for (const auto& item : seq.items()) {
        Row row;
        row.stem = item.stem;
        cv::Mat frame;
        try {
            frame = seq.load_image(item);
        } catch (const hal::ImageError& e) {
            std::fprintf(stderr, "%strack: %s: %s: frame skipped\n", progress.tty() ? "\n" : "", item.stem.c_str(),
                         e.what());
            ++skipped;
        }
        if (!frame.empty()) {
            if (!started) {
                tracker->reset(initial_params(o, *init, b, seq, *tracker, frame));
                started = true;
            }
            const auto t0 = std::chrono::steady_clock::now();
            row.result = tracker->track(frame);
            track_seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
            ++tracked;
            row.fitted = true;
        }
        Eigen::VectorXd p = row_vector(row, dims);
        if (live && row_valid(row)) p = live->push(p);
        if (offline) rows.push_back(row);
        else out.write(row, p);
        progress.step();
    }
    progress.finish();
    if (offline) {
        std::vector<Eigen::VectorXd> p;
        std::vector<bool> valid;
        for (const auto& r : rows) p.push_back(row_vector(r, dims)), valid.push_back(row_valid(r));
        p = ft::smooth_offline(p, ft::default_spans(dims), valid);
        for (std::size_t i = 0; i < rows.size(); ++i) out.write(rows[i], p[i]);
    }
    std::printf("track: %d frames (%d skipped), %s tracker, %.1f frames/s (%.3f ms per frame, tracking only)\n", tracked,
                skipped, ft::to_string(kind), tracked / std::max(track_seconds, 1e-9),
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
    c->add_option("--init", o->init,
                  "gsa:FILE | landmarks (fit to the first frame's landmark file) | auto | mean (default: landmarks)")
        ->check([](const std::string& text) {
            const auto init = ft::parse_init_spec(text, true);
            return init ? std::string() : init.error();
        });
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
