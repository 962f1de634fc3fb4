// `facecap pick`: chooses varied, sharp training frames from a training take; writes a frame list for
// `facecap adapt/train/enrol --list`.
#include <algorithm>
#include <cstdio>

#include "commands.hpp"
#include "facecap/hal/image_io.hpp"
#include "facecap/tracker/bundle.hpp"
#include "facecap/tracker/enrol.hpp"
#include "facecap/tracker/pick.hpp"
#include "facecap/tracker/tracker.hpp"
#include "outputs.hpp"
#include "sequence.hpp"

namespace facecap::tools {
namespace fs = std::filesystem;
namespace ft = facecap::tracker;

namespace {

struct Options {
    std::string session, sequence, frames, list, out, model, report;
    int count = 30;
    double blur_ratio = 0.5;
};

fs::path take_of(const Options& o) {
    if (!o.sequence.empty()) return o.sequence;
    const fs::path s(o.session);
    if (!fs::is_directory(s)) throw std::runtime_error(o.session + ": not a session directory");
    for (const fs::path& p : {s / "training" / "frames.y4m", s / "frames.y4m"})
        if (fs::is_regular_file(p)) return p;
    throw std::runtime_error(o.session + ": no training take (training/frames.y4m) in the session");
}

// The bounding box of a fit's vertices, widened by 10 %.
cv::Rect face_box(const Eigen::Matrix2Xd& v) {
    const double x0 = v.row(0).minCoeff(), x1 = v.row(0).maxCoeff(), y0 = v.row(1).minCoeff(),
                 y1 = v.row(1).maxCoeff();
    const double mx = 0.1 * (x1 - x0), my = 0.1 * (y1 - y0);
    return {static_cast<int>(x0 - mx), static_cast<int>(y0 - my), static_cast<int>(x1 - x0 + 2 * mx),
            static_cast<int>(y1 - y0 + 2 * my)};
}

int run(const Options& o) {
    if (o.session.empty() == o.sequence.empty())
        throw std::invalid_argument("give exactly one of --session and --sequence");
    if (o.count < 1) throw std::invalid_argument("--count must be at least 1");
    const fs::path take = take_of(o);
    const Sequence seq = Sequence::open(take, o.frames.empty() ? FrameSelection{} : parse_frames(o.frames),
                                        o.list.empty() ? std::nullopt : std::optional<fs::path>(o.list));
    std::optional<ft::ModelBundle> bundle;
    std::unique_ptr<ft::Tracker> tracker;
    if (!o.model.empty()) {
        bundle = ft::load_bundle(o.model);
        tracker = ft::make_tracker(*bundle, ft::TrackerKind::Fixed);
    }

    std::vector<std::string> stems;
    std::vector<Eigen::VectorXd> desc;
    std::vector<double> sharp;
    std::vector<std::string> state;
    bool started = false;
    int skipped = 0;
    for (const auto& item : seq.items()) {
        cv::Mat frame;
        try {
            frame = seq.load_image(item);
        } catch (const hal::ImageError& e) {
            std::fprintf(stderr, "pick: %s: %s: frame skipped\n", item.stem.c_str(), e.what());
            ++skipped;
            continue;
        }
        cv::Rect roi(frame.cols / 5, frame.rows / 5, frame.cols * 3 / 5, frame.rows * 3 / 5);
        if (tracker) {
            // The parameters of the generic model tracked through the take: pose and expression.
            if (!started) {
                const ft::FrameFit f = ft::first_fit(*bundle, frame);
                tracker->reset(f.params);
                started = true;
            }
            const ft::TrackResult r = tracker->track(frame);
            roi = face_box(ft::fit_vertices(*bundle, r.params));
            Eigen::VectorXd d(3 + r.params.alpha.size());
            d << r.params.pose.rx, r.params.pose.ry, r.params.pose.rz,
                Eigen::Map<const Eigen::VectorXd>(r.params.alpha.data(),
                                                  static_cast<Eigen::Index>(r.params.alpha.size()));
            desc.push_back(d);
            state.push_back(ft::to_string(r.state));
        } else {
            desc.push_back(ft::appearance_descriptor(frame));
            state.push_back("");
        }
        sharp.push_back(ft::sharpness(frame, roi));
        stems.push_back(item.stem);
    }
    if (stems.empty()) throw std::runtime_error(take.string() + ": no readable frame");

    ft::PickOptions popt;
    popt.count = o.count;
    popt.min_sharpness_ratio = o.blur_ratio;
    const ft::PickResult res = ft::pick_frames(desc, sharp, popt);
    std::vector<int> picked = res.picked;
    std::sort(picked.begin(), picked.end());
    const int blurred = static_cast<int>(std::count(res.blurred.begin(), res.blurred.end(), true));

    std::FILE* out = o.out.empty() ? stdout : open_for_write(o.out);
    for (int i : picked) std::fprintf(out, "%s\n", stems[static_cast<std::size_t>(i)].c_str());
    if (out != stdout) std::fclose(out);
    if (!o.report.empty()) {
        std::vector<int> order(stems.size(), 0);
        for (std::size_t k = 0; k < res.picked.size(); ++k)
            order[static_cast<std::size_t>(res.picked[k])] = static_cast<int>(k) + 1;
        std::FILE* rep = open_for_write(o.report);
        std::fprintf(rep, "image,sharpness,relative_sharpness,blurred,pick_order%s\n",
                     tracker ? ",state,rx,ry,rz" : "");
        for (std::size_t i = 0; i < stems.size(); ++i) {
            std::fprintf(rep, "%s,%.3f,%.4f,%d,%d", stems[i].c_str(), sharp[i],
                         sharp[i] / std::max(res.median_sharpness, 1e-12), res.blurred[i] ? 1 : 0, order[i]);
            if (tracker)
                std::fprintf(rep, ",%s,%.3f,%.3f,%.3f", state[i].c_str(), desc[i][0], desc[i][1], desc[i][2]);
            std::fprintf(rep, "\n");
        }
        std::fclose(rep);
    }
    std::fprintf(
        stderr,
        "pick: %zu frames read (%d skipped), %d blurred (sharpness < %.2f x median %.1f), %zu picked by %s\n",
        stems.size(), skipped, blurred, o.blur_ratio, res.median_sharpness, picked.size(),
        tracker ? "tracked pose and AUs of the model" : "appearance");
    if (static_cast<int>(picked.size()) < o.count)
        std::fprintf(stderr, "pick: only %zu sharp frames, fewer than --count %d\n", picked.size(), o.count);
    return 0;
}

}  // namespace

void register_pick(CLI::App& app, std::function<int()>& action) {
    auto o = std::make_shared<Options>();
    auto* c =
        app.add_subcommand("pick", "Choose varied, sharp training frames from a take; write a frame list");
    c->add_option("--session", o->session, "session folder with a training take (training/frames.y4m)");
    c->add_option("--sequence", o->sequence, "DIR (images/ + points/, or flat) or a .y4m file");
    c->add_option("--frames", o->frames, "START:STOP:STEP: the candidate frames (default all)");
    c->add_option("--list", o->list, "file of candidate stems, one per line");
    c->add_option("--count", o->count, "frames to pick")->check(CLI::Range(1, 100000));
    c->add_option("--out", o->out, "the frame list to write (default: standard output)");
    c->add_option("--model", o->model,
                  "generic bundle: spread the tracked pose and AUs (default: appearance)");
    c->add_option("--blur-ratio", o->blur_ratio,
                  "blurred: sharpness below this fraction of the take's median")
        ->check(CLI::Range(0.0, 1.0));
    c->add_option("--report", o->report, "CSV per frame: sharpness, blurred, pick order");
    c->callback([o, &action] { action = [o] { return run(*o); }; });
}

}  // namespace facecap::tools
