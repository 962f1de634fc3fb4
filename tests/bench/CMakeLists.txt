# facecap_bench: every Google Benchmark of the project in one executable.
add_executable(facecap_bench bench_main.cpp bench_model.cpp)
target_sources(facecap_bench PRIVATE bench_warp.cpp)
target_link_libraries(facecap_bench PRIVATE facecap::tracker benchmark::benchmark)
target_compile_definitions(facecap_bench PRIVATE FACECAP_DATA="${FACECAP_DATA}")
facecap_warnings(facecap_bench)
