// Benchmarks of the model equation: deformation and weak-perspective projection of all 113 vertices.
#include <benchmark/benchmark.h>

#include <cstdlib>
#include <string>
#include <vector>

#include "facecap/tracker/candide_model.hpp"
#include "facecap/tracker/face_model.hpp"

namespace ft = facecap::tracker;

static std::string data_dir() {
    const char* env = std::getenv("FACECAP_DATA");
    return env && *env ? env : FACECAP_DATA;
}

static void BM_ProjectModel(benchmark::State& state) {
    const auto model = ft::CandideModel::load(data_dir() + "/candide3/candide3.wfm");
    ft::ShapedModel shaped(model, std::vector<double>{}, ft::AuSelection::thesis_six(model));
    ft::FaceParams p;
    p.pose = {5, -10, 3, 160, 360, 288};
    p.alpha.assign(6, 0.1);
    for (auto _ : state) {
        auto v = shaped.project(p);
        benchmark::DoNotOptimize(v.data());
        p.pose.rx += 1e-9;
    }
}
BENCHMARK(BM_ProjectModel)->Repetitions(5)->ReportAggregatesOnly(true);
