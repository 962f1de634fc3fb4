// Tracker benchmarks on real Talking Face frames: warp, error, update, one evaluation (one AAA step) and one
// whole frame, for the conventional baseline, the float reference and the fixed-point path (scalar and NEON).
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cstdint>
#include <map>
#include <memory>
#include <vector>

#include "facecap/tracker/error_measure.hpp"
#include "facecap/tracker/internal/fixed_dot.hpp"
#include "facecap/tracker/internal/span_warp.hpp"
#include "facecap/tracker/texture_model.hpp"
#include "facecap/tracker/warp.hpp"
#include "tracker_bench_fixture.hpp"

namespace ft = facecap::tracker;
namespace fi = facecap::tracker::internal;
using facecap::bench::Kind;
using facecap::bench::TrackerBench;

namespace {

constexpr int kRepetitions = 5;

// Per-frame inputs of the stage benchmarks: the vertices at the float reference's result of each frame.
struct StageInputs {
    std::vector<Eigen::Matrix2Xd> vertices;      // float projection
    std::vector<std::vector<std::int32_t>> q16;  // deterministic projection, Q16.16
    std::vector<Eigen::VectorXf> j_baseline;     // baseline warp, normalised
    std::vector<Eigen::VectorXf> r_baseline;     // its residual image
    std::vector<fi::AlignedI16> samples;         // fixed warp, padded
    static const StageInputs& get() {
        static const std::unique_ptr<StageInputs> s = [] {
            const auto& t = TrackerBench::get();
            const auto& v = t.bundle.views[0];
            auto in = std::make_unique<StageInputs>();
            ft::ShapedModel shaped(t.bundle.model, t.bundle.base(), t.bundle.selection);
            facecap::bench::BaselineWarp bw(v);
            const fi::PackedView pv = fi::pack_view(t.bundle.quantized[0]);
            Eigen::VectorXf d, c, r;
            for (std::size_t i = 0; i < t.frames.size(); ++i) {
                in->vertices.push_back(shaped.project(t.reference[i]));
                Eigen::Matrix2Xd det(2, shaped.vertex_count());
                ft::project_deterministic(shaped, t.reference[i].to_vector(), det);
                in->q16.push_back(ft::vertices_to_q16(det));
                Eigen::VectorXf j;
                bw.warp(t.frames[i], in->vertices.back(), j);
                ft::normalize_texture(j);
                facecap::bench::baseline_error(v.texture, j, d, c, r);
                in->j_baseline.push_back(j);
                in->r_baseline.push_back(r);
                fi::AlignedI16 warped(static_cast<std::size_t>(pv.padded_pixels()));
                ft::warp_fixed(t.frames[i], in->q16.back(), v.lut, warped.data(), nullptr,
                               ft::WarpKernel::Scalar);
                in->samples.push_back(std::move(warped));
            }
            return in;
        }();
        return *s;
    }
};

bool kind_available(Kind k) {
    return !is_fixed(k) || fi::isa_available(isa_of(k));
}

#define SKIP_UNAVAILABLE(state, kind)                                \
    if (!kind_available(kind)) {                                     \
        (state).SkipWithError("these kernels do not exist on this CPU"); \
        return;                                                      \
    }

// ---- Warp ----

void BM_Warp(benchmark::State& state, Kind kind) {
    SKIP_UNAVAILABLE(state, kind);
    const auto& t = TrackerBench::get();
    const auto& in = StageInputs::get();
    const auto& v = t.bundle.views[0];
    const std::size_t n = t.frames.size();
    std::size_t i = 0;
    if (kind == Kind::Baseline) {
        facecap::bench::BaselineWarp bw(v);
        Eigen::VectorXf j;
        for (auto _ : state) {
            bw.warp(t.frames[i], in.vertices[i], j);
            benchmark::DoNotOptimize(j.data());
            i = (i + 1) % n;
        }
    } else if (kind == Kind::Float) {
        Eigen::VectorXf j(v.lut.pixel_count());
        for (auto _ : state) {
            ft::warp_float_bilinear(t.frames[i], in.vertices[i], v.lut, j.data());
            benchmark::DoNotOptimize(j.data());
            i = (i + 1) % n;
        }
    } else {
        fi::AlignedI16 s(static_cast<std::size_t>(v.lut.pixel_count()) + 8);
        const fi::ViewWarp warp(v.lut, isa_of(kind));  // as the fixed tracker warps
        for (auto _ : state) {
            warp.warp(t.frames[i], in.q16[i], v.lut, s.data());
            benchmark::DoNotOptimize(s.data());
            i = (i + 1) % n;
        }
    }
    state.SetItemsProcessed(state.iterations() * v.lut.pixel_count());
}

// ---- Error (from warped samples: normalisation + residual energy) ----

void BM_Error(benchmark::State& state, Kind kind) {
    SKIP_UNAVAILABLE(state, kind);
    const auto& t = TrackerBench::get();
    const auto& in = StageInputs::get();
    const auto& v = t.bundle.views[0];
    const std::size_t n = t.frames.size();
    std::size_t i = 0;
    if (kind == Kind::Baseline || kind == Kind::Float) {
        Eigen::VectorXf j, d, c, r;
        for (auto _ : state) {
            j = in.j_baseline[i];
            ft::normalize_texture(j);
            double e;
            if (kind == Kind::Baseline) {
                e = facecap::bench::baseline_error(v.texture, j, d, c, r);
            } else {
                e = static_cast<double>(v.texture.residual(j).squaredNorm());  // as the float reference
            }
            benchmark::DoNotOptimize(e);
            i = (i + 1) % n;
        }
    } else {
        const fi::PackedView pv = fi::pack_view(t.bundle.quantized[0]);
        const fi::Isa k = isa_of(kind);
        for (auto _ : state) {
            fi::FixedEvalState st;
            const double e = fi::packed_error(pv, v.cx, in.samples[i].data(), st, k);
            benchmark::DoNotOptimize(e);
            i = (i + 1) % n;
        }
    }
}

// ---- Update (dp = U r from the evaluation's residual) ----

void BM_Update(benchmark::State& state, Kind kind) {
    SKIP_UNAVAILABLE(state, kind);
    const auto& t = TrackerBench::get();
    const auto& in = StageInputs::get();
    const auto& v = t.bundle.views[0];
    const std::size_t n = t.frames.size();
    std::size_t i = 0;
    Eigen::VectorXd dp(v.update.rows());
    if (kind == Kind::Baseline) {
        Eigen::VectorXf u(v.update.rows());
        for (auto _ : state) {
            u.noalias() = v.update * in.r_baseline[i];
            dp = u.cast<double>();
            benchmark::DoNotOptimize(dp.data());
            i = (i + 1) % n;
        }
    } else if (kind == Kind::Float) {
        for (auto _ : state) {
            dp = (v.update * in.r_baseline[i]).cast<double>();  // as the float reference
            benchmark::DoNotOptimize(dp.data());
            i = (i + 1) % n;
        }
    } else {
        const fi::PackedView pv = fi::pack_view(t.bundle.quantized[0]);
        const fi::Isa k = isa_of(kind);
        std::vector<fi::FixedEvalState> states(n);
        for (std::size_t f = 0; f < n; ++f) fi::packed_error(pv, v.cx, in.samples[f].data(), states[f], k);
        for (auto _ : state) {
            fi::packed_update(pv, in.samples[i].data(), states[i], dp.data(), k);
            benchmark::DoNotOptimize(dp.data());
            i = (i + 1) % n;
        }
    }
}

// ---- One evaluation: projection, warp, error and update at a candidate (each AAA step makes 1 to 4) ----

void BM_Iteration(benchmark::State& state, Kind kind) {
    SKIP_UNAVAILABLE(state, kind);
    const auto& t = TrackerBench::get();
    auto tracker = facecap::bench::make_bench_tracker(t.bundle, kind);
    const std::size_t n = t.frames.size();
    std::vector<Eigen::VectorXd> p;
    for (std::size_t f = 0; f < n; ++f)
        p.push_back(t.reference[f == 0 ? 0 : f - 1].to_vector());  // last frame's
    Eigen::VectorXd dp(p[0].size());
    std::size_t i = 0;
    for (auto _ : state) {
        const double e = tracker->evaluate(t.frames[i], 0, p[i], dp);
        benchmark::DoNotOptimize(e);
        benchmark::DoNotOptimize(dp.data());
        i = (i + 1) % n;
    }
}

// ---- One whole frame: Tracker::track along the sequence ----

struct Accuracy {
    double mean_error = 0;  // points.yaml measure over the bench frames
    double max_dev_px = 0;  // largest vertex distance from the float reference's result
};

const Accuracy& accuracy_of(Kind kind) {
    static std::map<Kind, Accuracy> cache;
    auto it = cache.find(kind);
    if (it != cache.end()) return it->second;
    const auto& t = TrackerBench::get();
    auto tracker = facecap::bench::make_bench_tracker(t.bundle, kind);
    tracker->reset(t.start);
    ft::ShapedModel shaped(t.bundle.model, t.bundle.base(), t.bundle.selection);
    Accuracy a;
    for (std::size_t i = 0; i < t.frames.size(); ++i) {
        const ft::TrackResult r = tracker->track(t.frames[i]);
        const Eigen::Matrix2Xd v = shaped.project(r.params), ref = shaped.project(t.reference[i]);
        a.mean_error += ft::score_frame(&v, t.truth[i]).error / static_cast<double>(t.frames.size());
        a.max_dev_px = std::max(a.max_dev_px, (v - ref).colwise().norm().maxCoeff());
    }
    return cache[kind] = a;
}

void track_frames(benchmark::State& state, Kind kind) {
    SKIP_UNAVAILABLE(state, kind);
    const auto& t = TrackerBench::get();
    const Accuracy acc = accuracy_of(kind);
    auto tracker = facecap::bench::make_bench_tracker(t.bundle, kind);
    tracker->reset(t.start);
    const std::size_t n = t.frames.size();
    std::size_t i = 0;
    std::int64_t iterations = 0, evaluations = 0;
    ft::TrackResult r;
    for (auto _ : state) {
        if (i == n) {  // back to the first frame: restart from its landmark fit
            state.PauseTiming();
            tracker->reset(t.start);
            i = 0;
            state.ResumeTiming();
        }
        r = tracker->track(t.frames[i++]);
        iterations += r.iterations;
        evaluations += r.evaluations;
    }
    const double frames = static_cast<double>(state.iterations());
    state.counters["iterations_per_frame"] = static_cast<double>(iterations) / frames;
    state.counters["evaluations_per_frame"] = static_cast<double>(evaluations) / frames;
    state.counters["time_per_iteration"] = benchmark::Counter(
        static_cast<double>(iterations), benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
    state.counters["mean_error"] = acc.mean_error;
    state.counters["max_dev_vs_float_px"] = acc.max_dev_px;
    if (is_fixed(kind)) {
        // Tracker state plus one view's tables as the fixed path touches them per frame.
        const auto& v = t.bundle.views[0];
        const fi::PackedView pv = fi::pack_view(t.bundle.quantized[0]);
        const double bytes = static_cast<double>(pv.bytes()) +
                             static_cast<double>(v.lut.spans().size_bytes()) +
                             static_cast<double>(v.lut.triangles().size_bytes()) +
                             static_cast<double>(sizeof(ft::Tracker)) + 2.0 * pv.padded_pixels() +
                             static_cast<double>(t.bundle.model.vertex_count()) * (2 * 8 + 2 * 4 + 3 * 8);
        state.counters["state_and_tables_KiB"] = bytes / 1024.0;
    }
}

void BM_TrackFrame_Baseline(benchmark::State& s) {
    track_frames(s, Kind::Baseline);
}
void BM_TrackFrame_Float(benchmark::State& s) {
    track_frames(s, Kind::Float);
}
void BM_TrackFrame_Fixed(benchmark::State& s) {
    track_frames(s, Kind::Fixed);
}
void BM_TrackFrame_FixedScalar(benchmark::State& s) {
    track_frames(s, Kind::FixedScalar);
}
void BM_TrackFrame_FixedSse2(benchmark::State& s) {
    track_frames(s, Kind::FixedSse2);
}
void BM_TrackFrame_FixedNeon(benchmark::State& s) {
    track_frames(s, Kind::FixedNeon);
}

#define FACECAP_STAGE(stage, kind)                  \
    BENCHMARK_CAPTURE(BM_##stage, kind, Kind::kind) \
        ->Name("BM_" #stage "_" #kind)              \
        ->Unit(benchmark::kMicrosecond)             \
        ->Repetitions(kRepetitions)                 \
        ->ReportAggregatesOnly(true)
#define FACECAP_STAGES(stage)          \
    FACECAP_STAGE(stage, Baseline);    \
    FACECAP_STAGE(stage, Float);       \
    FACECAP_STAGE(stage, Fixed);       \
    FACECAP_STAGE(stage, FixedScalar); \
    FACECAP_STAGE(stage, FixedSse2);   \
    FACECAP_STAGE(stage, FixedNeon)

FACECAP_STAGES(Warp);
FACECAP_STAGES(Error);
FACECAP_STAGES(Update);
FACECAP_STAGES(Iteration);

#define FACECAP_FRAME(fn)               \
    BENCHMARK(fn)                       \
        ->Unit(benchmark::kMillisecond) \
        ->Repetitions(kRepetitions)     \
        ->ReportAggregatesOnly(true)    \
        ->MinTime(0.3)
FACECAP_FRAME(BM_TrackFrame_Baseline);
FACECAP_FRAME(BM_TrackFrame_Float);
FACECAP_FRAME(BM_TrackFrame_Fixed);
FACECAP_FRAME(BM_TrackFrame_FixedScalar);
FACECAP_FRAME(BM_TrackFrame_FixedSse2);
FACECAP_FRAME(BM_TrackFrame_FixedNeon);

}  // namespace
