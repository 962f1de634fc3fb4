// `facecap track`: runs the tracker over a recorded sequence; writes vertices.csv, params.csv, GSA files and
// overlays (the fitted mesh, state and view on every frame, as a video or JPEGs).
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
#include "overlay.hpp"
#include "progress.hpp"
#include "sequence.hpp"

namespace facecap::tools {
namespace fs = std::filesystem;
namespace ft = facecap::tracker;

namespace {

struct Options {
    std::string sequence, model, out, frames, list, init = "landmarks", smooth = "none", kind = "fixed", markup;
    std::string overlay, overlay_codec;  // --overlay OUT (a video file or a folder of JPEGs)
    bool gsa = false;
    std::vector<double> camera;  // fx, fy, cx, cy: pinhole tracking mode (docs/tracker.md)
    double head_mm = 90;
    double au_limit = 0;  // TrackerConfig::au_limit
};

struct Row {
    std::size_t index = 0;  // in seq.items()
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

// The mesh's colour on an overlay: yellow while tracking, orange while recovering, red when lost.
cv::Scalar state_colour(ft::TrackState s) {
    if (s == ft::TrackState::Tracking) return {0, 255, 255};
    if (s == ft::TrackState::Recovering) return {0, 165, 255};
    return {0, 0, 255};
}

// vertices.csv, params.csv, the GSA files and the overlays, a row at a time and flushed, so an interrupted run
// keeps its rows.
class TrackOutputs {
public:
    TrackOutputs(const Options& o, const ft::ModelBundle& b, const std::optional<ft::PinholeCamera>& camera,
                 const Sequence& seq)
        : o_(o), b_(b), seq_(seq), shaped_(b.model, b.base(), b.selection),
          vcsv_(fs::path(o.out) / "vertices.csv", b.model.vertex_count()),
          pc_(open_for_write(fs::path(o.out) / "params.csv")) {
        if (camera) shaped_.set_camera(*camera);  // vertices as the tracker projects them
        std::fprintf(pc_, "image,state,view,rx,ry,rz,scale,tx,ty");
        for (int i : b.selection.indices())
            std::fprintf(pc_, ",%s", b.model.animation_units[static_cast<std::size_t>(i)].key.c_str());
        std::fprintf(pc_, ",residual,iterations\n");
        std::fflush(pc_);
        if (!o.overlay.empty()) overlay_.emplace(o.overlay, o.overlay_codec, seq.fps_num(), seq.fps_den());
    }
    ~TrackOutputs() { std::fclose(pc_); }

    // Finishes the overlay video; returns its summary ("" without --overlay).
    std::string close() {
        if (!overlay_) return {};
        overlay_->close();
        return overlay_->summary();
    }
    TrackOutputs(const TrackOutputs&) = delete;
    TrackOutputs& operator=(const TrackOutputs&) = delete;

    // A frame; `p` is its (possibly smoothed) parameter vector when fitted, `frame` its image (empty when it
    // could not be read).
    void write(const Row& r, const Eigen::VectorXd& p, const cv::Mat& frame) {
        if (!r.fitted) {
            draw(r, nullptr, frame);
            vcsv_.row(r.stem, nullptr);
            std::fprintf(pc_, "%s,error,,,,,,,", r.stem.c_str());
            for (int k = 0; k < b_.selection.size(); ++k) std::fputc(',', pc_);
            std::fprintf(pc_, ",,\n");
        } else {
            const ft::FaceParams fp = ft::FaceParams::from_vector(p);
            const Eigen::Matrix2Xd v = shaped_.project(fp);
            draw(r, &v, frame);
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
    // The overlay of a frame: the mesh in the state's colour and a caption; a frame that could not be read is a
    // grey frame saying so (a video keeps one frame per row).
    void draw(const Row& r, const Eigen::Matrix2Xd* v, const cv::Mat& frame) {
        if (!overlay_) return;
        if (!frame.empty()) last_size_ = frame.size();
        if (last_size_.empty()) return;  // nothing read yet: no size to draw on
        cv::Mat bgr = frame.empty() ? cv::Mat(last_size_, CV_8UC3, cv::Scalar::all(96)) : overlay_canvas(frame);
        char line[160];
        std::snprintf(line, sizeof line, "%s   frame %zu/%zu", r.stem.c_str(), r.index + 1, seq_.items().size());
        std::vector<std::string> caption{line};
        if (v) {
            draw_mesh(bgr, b_.model, *v, state_colour(r.result.state));
            std::snprintf(line, sizeof line, "%s   view %d of %zu", ft::to_string(r.result.state), r.result.view,
                          b_.views.size());
            caption.emplace_back(line);
            std::snprintf(line, sizeof line, "quality %.2f   %d iterations", r.result.relative, r.result.iterations);
            caption.emplace_back(line);
        } else {
            caption.emplace_back("frame unreadable: skipped");
        }
        draw_caption(bgr, caption);
        overlay_->write(r.stem, bgr);
    }

    const Options& o_;
    const ft::ModelBundle& b_;
    const Sequence& seq_;
    ft::ShapedModel shaped_;
    std::optional<OverlayWriter> overlay_;
    cv::Size last_size_;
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
    TrackOutputs out(o, b, config.camera, seq);
    std::vector<Row> rows;  // kept for --smooth offline only
    bool started = false;
    double track_seconds = 0;
    int tracked = 0, skipped = 0;
    Progress progress("track", "frames", seq.items().size(), Progress::stderr_is_tty());
    for (std::size_t i = 0; i < seq.items().size(); ++i) {
        const SequenceItem& item = seq.items()[i];
        Row row;
        row.index = i;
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
        else out.write(row, p, frame);
        progress.step();
    }
    progress.finish();
    if (offline) {
        std::vector<Eigen::VectorXd> p;
        std::vector<bool> valid;
        for (const auto& r : rows) p.push_back(row_vector(r, dims)), valid.push_back(row_valid(r));
        p = ft::smooth_offline(p, ft::default_spans(dims), valid);
        // The frames again for the overlays (not kept in memory during the run).
        for (std::size_t i = 0; i < rows.size(); ++i)
            out.write(rows[i], p[i], o.overlay.empty() || !rows[i].fitted ? cv::Mat() : seq.load_image(seq.items()[rows[i].index]));
    }
    const std::string overlay = out.close();
    std::printf("track: %d frames (%d skipped), %s tracker, %.1f frames/s (%.3f ms per frame, tracking only)\n", tracked,
                skipped, ft::to_string(kind), tracked / std::max(track_seconds, 1e-9),
                1000 * track_seconds / std::max(tracked, 1));
    if (!overlay.empty()) std::printf("track: overlays %s\n", overlay.c_str());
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
    c->add_option("--overlay", o->overlay,
                  "draw the fitted mesh, state and view on every frame: a video FILE (.mp4 .mkv .mov, needs FFmpeg) "
                  "or a DIR of <stem>.jpg");
    c->add_option("--overlay-codec", o->overlay_codec,
                  "FFmpeg encoder of an overlay video (default libx264, else mpeg4; ffv1 for lossless in .mkv)");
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
