# facecap_bench: every Google Benchmark of the project in one executable.
add_executable(facecap_bench bench_main.cpp bench_model.cpp)
target_sources(facecap_bench PRIVATE bench_warp.cpp)
target_link_libraries(facecap_bench PRIVATE facecap::tracker benchmark::benchmark)
target_compile_definitions(facecap_bench PRIVATE FACECAP_DATA="${FACECAP_DATA}")
facecap_warnings(facecap_bench)

# Tracker benchmarks (baseline, float, fixed scalar/NEON) on real Talking Face frames; the conventional baseline
# tracker lives in the fixture library (benchmark suite only, not shipped).
add_library(facecap_tracker_bench_fixture STATIC tracker_bench_fixture.cpp)
target_link_libraries(facecap_tracker_bench_fixture PUBLIC facecap::tracker facecap::hal)
target_compile_definitions(facecap_tracker_bench_fixture PRIVATE FACECAP_DATA="${FACECAP_DATA}")
facecap_warnings(facecap_tracker_bench_fixture)
target_sources(facecap_bench PRIVATE bench_tracker.cpp)
target_link_libraries(facecap_bench PRIVATE facecap_tracker_bench_fixture)

# Fixed-work driver for toolchain/count-instructions.sh (callgrind natively, qemu for aarch64).
add_executable(facecap_track_count track_count.cpp)
target_link_libraries(facecap_track_count PRIVATE facecap_tracker_bench_fixture)
facecap_warnings(facecap_track_count)
