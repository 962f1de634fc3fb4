# libFuzzer targets for every parser and request handler (issue 22), built by the `fuzz` preset only
# (Debian clang 14, -fsanitize=fuzzer,address,undefined on every file). Seed corpora:
# tests/fuzz/corpus/<target>/. Run one: build/fuzz/bin/fuzz_gsa -seed=1 -runs=20000 tests/fuzz/corpus/fuzz_gsa
# (CI: toolchain/run-fuzz.sh, which runs every target listed in FACECAP_FUZZ_TARGETS).

# A product library cut down to the sources the targets reach (what the linker takes from it), compiled
# with the product target's include directories and definitions: the fuzz stage's clang build then leaves
# out the cameras, GPIO, pipeline and tracker code no parser calls (docs/fuzzing.md). A source added to
# a parser's closure shows as a link error of its target.
function(facecap_fuzz_library name product)
  cmake_parse_arguments(F "" "" "SOURCES;LIBS" ${ARGN})
  get_target_property(_dir ${product} SOURCE_DIR)
  list(TRANSFORM F_SOURCES PREPEND ${_dir}/)
  add_library(${name} STATIC ${F_SOURCES})
  target_include_directories(${name} PUBLIC $<TARGET_PROPERTY:${product},INCLUDE_DIRECTORIES>)
  target_compile_definitions(${name} PRIVATE $<TARGET_PROPERTY:${product},COMPILE_DEFINITIONS>)
  target_link_libraries(${name} PUBLIC ${F_LIBS})
  facecap_warnings(${name})
endfunction()

set(_fuzz_targets)
function(facecap_fuzz name)
  cmake_parse_arguments(F "" "" "LIBS" ${ARGN})
  add_executable(${name} ${name}.cpp)
  target_link_libraries(${name} PRIVATE ${F_LIBS})
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  target_compile_definitions(${name} PRIVATE FACECAP_DATA_DEFAULT="${FACECAP_DATA}")
  facecap_warnings(${name})
  set(_fuzz_targets ${_fuzz_targets} ${name} PARENT_SCOPE)
endfunction()

# The model readers and what a bundle builds from its payload (face model, texture models, fixed point).
facecap_fuzz_library(fuzz_lib_tracker facecap_tracker
  SOURCES src/line_reader.cpp src/candide_model.cpp src/gsa.cpp src/landmarks.cpp src/bundle.cpp
          src/face_model.cpp src/normalized_face.cpp src/bary_lut.cpp src/warp_float.cpp src/warp_fixed.cpp
          src/texture_model.cpp src/training.cpp src/adapt.cpp src/quantized.cpp src/enrol.cpp src/tracker.cpp
          src/tracker_float.cpp src/tracker_fixed.cpp src/view_policy.cpp src/kernels.cpp src/span_warp.cpp
          src/triangle_warp.cpp src/fixed_dot.cpp src/smoothing.cpp src/model_name.cpp src/blendshapes.cpp
  LIBS Eigen3::Eigen facecap::opencv ZLIB::ZLIB)
# Image and Y4M decoding.
facecap_fuzz_library(fuzz_lib_hal facecap_hal
  SOURCES src/image_io.cpp src/y4m.cpp src/file_util.cpp
  LIBS Threads::Threads facecap::opencv PkgConfig::LIBTURBOJPEG)
# Board files: YAML, the key table, ${VAR} expansion, camera controls.
facecap_fuzz_library(fuzz_lib_board facecap_board
  SOURCES src/config.cpp src/expand.cpp src/yaml_reader.cpp src/camera_controls.cpp
  LIBS facecap::opencv facecap::yaml_cpp)
# The daemon's take-argument parser and log escaping (controller.cpp).
facecap_fuzz_library(fuzz_lib_daemon facecapd_core SOURCES src/controller.cpp LIBS facecap::session)

facecap_fuzz(fuzz_wfm LIBS fuzz_lib_tracker)
facecap_fuzz(fuzz_gsa LIBS fuzz_lib_tracker)
facecap_fuzz(fuzz_blend LIBS fuzz_lib_tracker)
facecap_fuzz(fuzz_bundle LIBS fuzz_lib_tracker ZLIB::ZLIB)
facecap_fuzz(fuzz_landmarks LIBS fuzz_lib_tracker)
facecap_fuzz(fuzz_y4m LIBS fuzz_lib_hal)
facecap_fuzz(fuzz_jpeg LIBS fuzz_lib_hal)
facecap_fuzz(fuzz_board LIBS fuzz_lib_board)
facecap_fuzz(fuzz_packet LIBS facecap::downstream)
facecap_fuzz(fuzz_control_server LIBS facecap::downstream)
facecap_fuzz(fuzz_control_socket LIBS facecap::control fuzz_lib_daemon)
facecap_fuzz(fuzz_recovery LIBS facecap::session)
# The studio's HTTP API over its session (facecap_studio's and facecap_tool_common's sources, the embedded
# page), on the tracker code a fit, a save and a model check reach.
if(FACECAP_HAVE_STUDIO)
  find_package(nlohmann_json 3 CONFIG REQUIRED)
  get_target_property(_studio_sources facecap_studio SOURCES)
  get_target_property(_common_sources facecap_tool_common SOURCES)
  get_target_property(_tools_dir facecap_studio SOURCE_DIR)
  set(_sources ${_studio_sources} ${_common_sources})
  list(TRANSFORM _sources PREPEND ${_tools_dir}/)
  add_library(fuzz_lib_studio STATIC ${_sources})
  target_include_directories(fuzz_lib_studio PUBLIC ${_tools_dir}/facecap)
  target_link_libraries(fuzz_lib_studio PUBLIC fuzz_lib_tracker fuzz_lib_hal nlohmann_json::nlohmann_json
                                               facecap_studio_assets)
  facecap_warnings(fuzz_lib_studio)
  facecap_fuzz(fuzz_studio_api LIBS fuzz_lib_studio)
endif()
add_custom_target(fuzz_targets DEPENDS ${_fuzz_targets})
set(FACECAP_FUZZ_TARGETS ${_fuzz_targets} CACHE INTERNAL "the libFuzzer targets (toolchain/run-fuzz.sh runs each)")
