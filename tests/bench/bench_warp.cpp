// Benchmarks of the warp kernels (720x576 frame, frontal 64x70 normalised face), the LUT build and the
// renderer.
#include <benchmark/benchmark.h>

#include <cstdint>
#include <cstdlib>
#include <string>
#include <vector>

#include "facecap/tracker/bary_lut.hpp"
#include "facecap/tracker/candide_model.hpp"
#include "facecap/tracker/face_model.hpp"
#include "facecap/tracker/normalized_face.hpp"
#include "facecap/tracker/render.hpp"
#include "facecap/tracker/warp.hpp"

namespace ft = facecap::tracker;

namespace {

std::string data_dir() {
    const char* env = std::getenv("FACECAP_DATA");
    return env && *env ? env : FACECAP_DATA;
}

// Everything a warp needs, built once: model, face, LUT, a noise frame and the vertices of a typical pose.
struct WarpFixture {
    ft::CandideModel model = ft::CandideModel::load(data_dir() + "/candide3/candide3.wfm");
    ft::NormalizedFace face = ft::NormalizedFace::frontal(model);
    ft::BaryLut lut = ft::BaryLut::build(face);
    cv::Mat frame = cv::Mat(576, 720, CV_8UC1);
    Eigen::Matrix2Xd vertices;
    std::vector<std::int32_t> vertices_q16;
    WarpFixture() {
        cv::randu(frame, 0, 256);
        ft::ShapedModel shaped(model, std::vector<double>{}, ft::AuSelection::thesis_six(model));
        ft::FaceParams p;
        p.pose = {5, -10, 3, 160, 360, 288};
        p.alpha.assign(6, 0.1);
        vertices = shaped.project(p);
        vertices_q16 = ft::vertices_to_q16(vertices);
    }
    static WarpFixture& get() {
        static WarpFixture f;
        return f;
    }
};

void BM_WarpFloatNearest(benchmark::State& state) {
    auto& f = WarpFixture::get();
    std::vector<float> out(static_cast<std::size_t>(f.lut.pixel_count()));
    for (auto _ : state) {
        if (!ft::warp_float_nearest(f.frame, f.vertices, f.lut, out.data()).ok()) {
            state.SkipWithError("warp failed");
            return;
        }
        benchmark::DoNotOptimize(out.data());
    }
    state.SetItemsProcessed(state.iterations() * f.lut.pixel_count());
}
BENCHMARK(BM_WarpFloatNearest);

void BM_WarpFloatBilinear(benchmark::State& state) {
    auto& f = WarpFixture::get();
    std::vector<float> out(static_cast<std::size_t>(f.lut.pixel_count()));
    for (auto _ : state) {
        if (!ft::warp_float_bilinear(f.frame, f.vertices, f.lut, out.data()).ok()) {
            state.SkipWithError("warp failed");
            return;
        }
        benchmark::DoNotOptimize(out.data());
    }
    state.SetItemsProcessed(state.iterations() * f.lut.pixel_count());
}
BENCHMARK(BM_WarpFloatBilinear);

void BM_WarpFixed(benchmark::State& state) {
    auto& f = WarpFixture::get();
    const auto kernel = static_cast<ft::WarpKernel>(state.range(0));
    if (!ft::warp_kernel_available(kernel)) {
        state.SkipWithError("kernel not available on this CPU");
        return;
    }
    state.SetLabel(ft::to_string(kernel));
    std::vector<std::int16_t> out(static_cast<std::size_t>(f.lut.pixel_count()));
    std::vector<std::uint8_t> valid(static_cast<std::size_t>(f.lut.pixel_count()));
    for (auto _ : state) {
        if (!ft::warp_fixed(f.frame, f.vertices_q16, f.lut, out.data(), valid.data(), kernel).ok()) {
            state.SkipWithError("warp failed");
            return;
        }
        benchmark::DoNotOptimize(out.data());
    }
    state.SetItemsProcessed(state.iterations() * f.lut.pixel_count());
}
BENCHMARK(BM_WarpFixed)
    ->Arg(static_cast<int>(ft::WarpKernel::Scalar))
    ->Arg(static_cast<int>(ft::WarpKernel::Neon));

void BM_BaryLutBuild(benchmark::State& state) {
    auto& f = WarpFixture::get();
    for (auto _ : state) {
        auto lut = ft::BaryLut::build(f.face);
        benchmark::DoNotOptimize(lut.pixel_count());
    }
}
BENCHMARK(BM_BaryLutBuild)->Unit(benchmark::kMicrosecond);

void BM_RenderFace(benchmark::State& state) {
    auto& f = WarpFixture::get();
    const cv::Mat tex(f.face.height(), f.face.width(), CV_8UC1, cv::Scalar(128));
    cv::Mat frame = f.frame.clone();
    for (auto _ : state) {
        ft::render_face(tex, f.face, f.vertices, frame);
        benchmark::DoNotOptimize(frame.data);
    }
}
BENCHMARK(BM_RenderFace)->Unit(benchmark::kMicrosecond);

}  // namespace
