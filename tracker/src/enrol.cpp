// Automatic first fit with a generic bundle, and the bootstrapping of an actor bundle from its own frames.
#include "facecap/tracker/enrol.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "facecap/tracker/adapt.hpp"

namespace facecap::tracker {

namespace {

// Bounds that keep a fit a face: the AAA update of an appearance model that does not know the person can
// run away along the AUs on frames it explains badly.
struct Bounds {
    double rot_deg = 35;
    double au = 1.2;
};

void clamp_params(Eigen::VectorXd& p, const Bounds& b) {
    for (int i = 0; i < 3; ++i) p[i] = std::clamp(p[i], -b.rot_deg, b.rot_deg);
    for (int i = FaceParams::kPoseDims; i < p.size(); ++i) p[i] = std::clamp(p[i], -b.au, b.au);
}

// The AAA loop of Tracker::fit with the parameters clamped to `bounds`, optionally with the AUs held.
FrameFit bounded_fit(Tracker& tracker, const cv::Mat& frame, const FaceParams& start, int view,
                     bool pose_only, const Bounds& bounds, int max_iterations = 30) {
    const ViewModel& vm = tracker.bundle().views[static_cast<std::size_t>(view)];
    Eigen::VectorXd p = start.to_vector();
    clamp_params(p, bounds);
    const int n = static_cast<int>(p.size());
    Eigen::VectorXd dp(n), cand(n);
    int oof = 0;
    double e = tracker.evaluate(frame, view, p, dp, &oof);
    if (pose_only) dp.tail(n - FaceParams::kPoseDims).setZero();
    for (int it = 0; it < max_iterations && std::isfinite(e); ++it) {
        bool accepted = false;
        double step = 1.0;
        for (int k = 0; k <= tracker.config().max_halvings; ++k, step *= 0.5) {
            cand = p + step * dp;
            clamp_params(cand, bounds);
            int oof2 = 0;
            const double e2 = tracker.error(frame, view, cand, &oof2);
            if (e2 <= e) {
                p.swap(cand);
                tracker.update(dp);  // only an accepted step needs its update
                if (pose_only) dp.tail(n - FaceParams::kPoseDims).setZero();
                e = e2;
                oof = oof2;
                accepted = true;
                break;
            }
        }
        if (!accepted || dp.isZero(0)) break;
    }
    FrameFit f;
    f.params = FaceParams::from_vector(p);
    f.residual = e;
    f.relative = std::isfinite(e) ? e / (vm.cx * vm.train_residual) : std::numeric_limits<double>::infinity();
    f.out_of_frame = oof;
    f.view = view;
    return f;
}

bool better(const FrameFit& a, const FrameFit& b, int pixels, double max_oof) {
    const bool a_ok = a.out_of_frame <= max_oof * pixels, b_ok = b.out_of_frame <= max_oof * pixels;
    if (a_ok != b_ok) return a_ok;
    return a.relative < b.relative;
}

// Refines a fit with AAA runs from small perturbations of its pose (and its AUs reset), kept when better.
FrameFit refine(Tracker& tracker, const cv::Mat& frame, FrameFit best, const FirstFitOptions& opt,
                const Bounds& bounds) {
    const int pixels = tracker.bundle().views[static_cast<std::size_t>(best.view)].lut.pixel_count();
    for (int round = 0; round < opt.refine_rounds; ++round) {
        bool improved = false;
        const FaceParams base = best.params;
        std::vector<FaceParams> starts;
        for (int j : {0, 1, 2}) {
            for (double d : {-6.0, 6.0}) {
                FaceParams s = base;
                (j == 0 ? s.pose.rx : j == 1 ? s.pose.ry : s.pose.rz) += d;
                starts.push_back(s);
            }
        }
        for (double f : {0.93, 1.07}) {
            FaceParams s = base;
            s.pose.scale *= f;
            starts.push_back(s);
        }
        FaceParams neutral = base;
        std::fill(neutral.alpha.begin(), neutral.alpha.end(), 0.0);
        starts.push_back(neutral);
        for (const auto& s : starts) {
            FrameFit f = bounded_fit(tracker, frame, s, best.view, false, bounds);
            if (better(f, best, pixels, opt.max_out_of_frame) && f.relative < best.relative * (1 - 1e-6)) {
                best = f;
                improved = true;
            }
        }
        if (!improved) break;
    }
    return best;
}

void judge(FrameFit& f, int pixels, const FirstFitOptions& opt) {
    f.fitted = false;
    f.reason.clear();
    char buf[160];
    if (!std::isfinite(f.relative)) {
        f.reason = "no start gave a finite residual (a frame without contrast?)";
    } else if (f.out_of_frame > opt.max_out_of_frame * pixels) {
        std::snprintf(buf, sizeof buf, "the best fit has %d of %d samples outside the frame", f.out_of_frame,
                      pixels);
        f.reason = buf;
    } else if (f.relative > opt.max_relative) {
        std::snprintf(buf, sizeof buf, "the best fit's relative residual %.1f is above %.1f (no face found)",
                      f.relative, opt.max_relative);
        f.reason = buf;
    } else {
        f.fitted = true;
    }
}

void check_frame(const cv::Mat& frame) {
    if (frame.empty() || frame.type() != CV_8UC1)
        throw std::invalid_argument("first_fit: the frame must be a non-empty CV_8UC1 image");
}

}  // namespace

FrameFit first_fit(const ModelBundle& bundle, const cv::Mat& frame, const FirstFitOptions& opt) {
    check_frame(frame);
    auto tracker = make_tracker(bundle, opt.kind);
    const Bounds bounds;
    const int view = tracker->choose_view(bundle.mean_params.pose.ry, -1);
    const int pixels = bundle.views[static_cast<std::size_t>(view)].lut.pixel_count();

    // Stage 1: pose only from every start (the AUs at the training mean).
    std::vector<FrameFit> coarse;
    {
        const TrackResult a = tracker->acquire(frame);
        FrameFit f;
        f.params = a.params;
        f.residual = a.residual;
        f.relative = a.relative;
        f.out_of_frame = a.out_of_frame;
        f.view = a.view;
        coarse.push_back(f);
    }
    const FaceParams& m = bundle.mean_params;
    for (double sc : opt.scales)
        for (double dy : opt.dy)
            for (double dx : opt.dx) {
                FaceParams s = m;
                s.pose.scale *= sc;
                s.pose.tx = frame.cols * (0.5 + dx);
                s.pose.ty = frame.rows * (0.5 + dy);
                coarse.push_back(bounded_fit(*tracker, frame, s, view, true, bounds, 20));
            }
    std::sort(coarse.begin(), coarse.end(), [&](const FrameFit& a, const FrameFit& b) {
        return better(a, b, pixels, opt.max_out_of_frame);
    });

    // Stage 2: every parameter from the best few distinct starts.
    FrameFit best;
    best.relative = std::numeric_limits<double>::infinity();
    best.out_of_frame = std::numeric_limits<int>::max();
    std::vector<Pose> tried;
    for (const auto& c : coarse) {
        if (tried.size() >= 4) break;
        const bool dup = std::any_of(tried.begin(), tried.end(), [&](const Pose& q) {
            return std::hypot(q.tx - c.params.pose.tx, q.ty - c.params.pose.ty) < 0.1 * c.params.pose.scale &&
                   std::abs(q.scale / c.params.pose.scale - 1) < 0.05;
        });
        if (dup) continue;
        tried.push_back(c.params.pose);
        FrameFit f = bounded_fit(*tracker, frame, c.params, c.view, false, bounds);
        if (better(f, best, pixels, opt.max_out_of_frame)) best = f;
    }
    best = refine(*tracker, frame, best, opt, bounds);
    judge(best, pixels, opt);
    return best;
}

Gsa fit_to_gsa(const ModelBundle& bundle, const FaceParams& params) {
    return to_gsa(bundle.model, params.pose, bundle.shape.sigma,
                  expand_alpha(bundle.model, bundle.selection, params.alpha));
}

Eigen::Matrix2Xd fit_vertices(const ModelBundle& bundle, const FaceParams& params) {
    const ShapedModel shaped(bundle.model, bundle.base(), bundle.selection);
    return shaped.project(params);
}

ModelBundle train_actor(const ModelBundle& generic, const std::vector<EnrolFrame>& frames,
                        const std::vector<FrameFit>& fits, const PersonShape& shape,
                        const BundleOptions& options) {
    if (frames.size() != fits.size()) throw std::invalid_argument("train_actor: one fit per frame is needed");
    const Eigen::Matrix3Xd base = person_base(generic.model, shape);
    std::vector<TrainingSample> samples;
    for (std::size_t i = 0; i < frames.size(); ++i) {
        if (!fits[i].fitted) continue;
        TrainingSample s;
        s.name = frames[i].name;
        s.frame = frames[i].frame;
        s.base = base;
        s.params = fits[i].params;
        samples.push_back(std::move(s));
    }
    if (samples.size() < 3) throw std::invalid_argument("train_actor: fewer than 3 fitted frames");
    return train_bundle(generic.wfm_text, generic.aus, shape, samples, options);
}

EnrolResult enrol(const ModelBundle& generic, const std::vector<EnrolFrame>& frames,
                  const EnrolOptions& opt) {
    auto say = [&](const std::string& s) {
        if (opt.progress) opt.progress(s);
    };
    EnrolResult res;
    res.shape = generic.shape;
    const Bounds bounds;
    const std::size_t n = frames.size();
    for (const auto& f : frames) check_frame(f.frame);

    // Round 0: the generic first fit.
    std::vector<FrameFit> fits(n);
    for (std::size_t i = 0; i < n; ++i) {
        fits[i] = first_fit(generic, frames[i].frame, opt.first);
        char buf[200];
        std::snprintf(buf, sizeof buf, "round 0: %s: %s (relative %.2f)", frames[i].name.c_str(),
                      fits[i].fitted ? "fitted" : fits[i].reason.c_str(), fits[i].relative);
        say(buf);
    }
    auto summarize = [&](const std::vector<FrameFit>& cur, const std::vector<FrameFit>* prev) {
        EnrolRound r;
        double rel = 0, shift = 0;
        int shifted = 0;
        for (std::size_t i = 0; i < n; ++i) {
            if (!cur[i].fitted) continue;
            ++r.fitted;
            rel += cur[i].relative;
            if (prev && (*prev)[i].fitted) {
                const Eigen::Matrix2Xd a = fit_vertices(generic, cur[i].params),
                                       b = fit_vertices(generic, (*prev)[i].params);
                shift += (a - b).colwise().norm().mean();
                ++shifted;
            }
        }
        r.mean_relative = r.fitted ? rel / r.fitted : 0;
        r.mean_shift_px = shifted ? shift / shifted : 0;
        return r;
    };
    res.rounds.push_back(summarize(fits, nullptr));
    {
        char buf[160];
        std::snprintf(buf, sizeof buf,
                      "round 0 (generic): %d of %zu frames fitted, mean relative residual %.2f",
                      res.rounds[0].fitted, n, res.rounds[0].mean_relative);
        say(buf);
    }
    if (res.rounds[0].fitted < 3)
        throw std::invalid_argument("enrol: only " + std::to_string(res.rounds[0].fitted) + " of " +
                                    std::to_string(n) +
                                    " frames could be fitted with the generic model (at least 3 are needed)");

    BundleOptions bopt = opt.bundle;
    std::vector<FrameFit> best_fits = fits;
    double best_rel = std::numeric_limits<double>::infinity();
    for (int round = 1; round <= opt.rounds; ++round) {
        std::vector<std::size_t> fitted;
        for (std::size_t i = 0; i < n; ++i)
            if (fits[i].fitted) fitted.push_back(i);
        const int folds = std::clamp(opt.folds, 2, static_cast<int>(fitted.size()));
        std::vector<FrameFit> next = fits;
        for (int fold = 0; fold < folds; ++fold) {
            // The fold's frames are re-fitted by a model trained on the other fitted frames.
            std::vector<FrameFit> train_fits = fits;
            std::vector<std::size_t> held;
            for (std::size_t k = 0; k < fitted.size(); ++k)
                if (static_cast<int>(k % static_cast<std::size_t>(folds)) == fold) {
                    train_fits[fitted[k]].fitted = false;
                    held.push_back(fitted[k]);
                }
            ModelBundle actor;
            try {
                actor = train_actor(generic, frames, train_fits, res.shape, bopt);
            } catch (const std::exception& e) {
                say(std::string("round ") + std::to_string(round) + ": fold model not trained: " + e.what());
                continue;
            }
            auto tracker = make_tracker(actor, opt.first.kind);
            for (std::size_t i : held) {
                const int view = tracker->choose_view(fits[i].params.pose.ry, -1);
                const int pixels = actor.views[static_cast<std::size_t>(view)].lut.pixel_count();
                FrameFit f = bounded_fit(*tracker, frames[i].frame, fits[i].params, view, false, bounds);
                f = refine(*tracker, frames[i].frame, f, opt.first, bounds);
                judge(f, pixels, opt.first);
                if (f.fitted) next[i] = f;  // a frame the fold model cannot fit keeps its previous fit
            }
        }
        // Frames the generic model could not fit: searched again with a model of every fitted frame.
        bool any_unfitted = false;
        for (std::size_t i = 0; i < n; ++i) any_unfitted |= !fits[i].fitted;
        if (any_unfitted) {
            try {
                const ModelBundle actor = train_actor(generic, frames, fits, res.shape, bopt);
                for (std::size_t i = 0; i < n; ++i)
                    if (!fits[i].fitted) {
                        next[i] = first_fit(actor, frames[i].frame, opt.first);
                        if (next[i].fitted)
                            say("round " + std::to_string(round) + ": " + frames[i].name +
                                " fitted by the actor model");
                    }
            } catch (const std::exception& e) {
                say(std::string("round ") + std::to_string(round) + ": actor model not trained: " + e.what());
            }
        }
        res.rounds.push_back(summarize(next, &fits));
        const EnrolRound& r = res.rounds.back();
        char buf[200];
        std::snprintf(
            buf, sizeof buf,
            "round %d: %d of %zu frames fitted, mean held-out relative residual %.2f, mean shift %.2f px",
            round, r.fitted, n, r.mean_relative, r.mean_shift_px);
        say(buf);
        fits = next;
        if (r.fitted >= 3 && r.mean_relative < best_rel) {
            best_rel = r.mean_relative;
            best_fits = fits;
            res.best_round = round;
        }
    }
    res.fits = best_fits;
    return res;
}

}  // namespace facecap::tracker
