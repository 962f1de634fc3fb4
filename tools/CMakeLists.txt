# tools: the host command line `facecap` (on CLI11).
# What the commands share (sequences, outputs, person files), also linked by the studio's tests and fuzzers.
add_library(facecap_tool_common STATIC facecap/sequence.cpp facecap/outputs.cpp facecap/person_file.cpp
                                       facecap/overlay.cpp facecap/png_io.cpp facecap/video_io.cpp
                                       facecap/svg_plot.cpp facecap/track_plot.cpp)
target_include_directories(facecap_tool_common PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/facecap)
target_link_libraries(facecap_tool_common PUBLIC facecap::tracker facecap::hal)
facecap_warnings(facecap_tool_common)

# Video files (MP4/MOV/MKV/AVI/WebM input, overlay videos) through FFmpeg and PNG frames through libspng: host
# tools only, found with pkg-config. Never in a cross build (the arm64 `facecap` and the unit's package do not
# link them); where they are absent the sequence reader refuses a video or PNG frames with a message naming the
# packages, and `track --overlay` writes JPEGs only.
# An arm64 build (the unit's: cross, or native on a Pi with toolchain/build-packages.sh) has every host-only library
# off by default, the studio's too (below): the unit's programs never link one (docs/daemon.md, "Packaging").
if(CMAKE_SYSTEM_PROCESSOR MATCHES "^(aarch64|arm64)$")
  set(_host_libs_default OFF)
else()
  set(_host_libs_default ON)
endif()
# facecap_tool_feature(NAME WHAT PACKAGES MODULE...): with FACECAP_WITH_<NAME> (default ON, OFF for arm64) and not
# cross-compiling, looks for the pkg-config MODULEs; found, facecap_tool_common links them and is built with
# FACECAP_HAVE_<NAME>=1. Sets the cache entry FACECAP_HAVE_<NAME> (the tests read it) and says in the configure log which it is.
function(facecap_tool_feature name what packages)
  option(FACECAP_WITH_${name} "${what} in the host tools where ${packages} are found (default OFF for arm64)"
         ${_host_libs_default})
  if(FACECAP_WITH_${name} AND NOT CMAKE_CROSSCOMPILING)
    pkg_check_modules(FEATURE_${name} QUIET IMPORTED_TARGET ${ARGN})
  endif()
  if(FEATURE_${name}_FOUND)
    target_link_libraries(facecap_tool_common PRIVATE PkgConfig::FEATURE_${name})
    target_compile_definitions(facecap_tool_common PRIVATE FACECAP_HAVE_${name}=1)
    list(GET ARGN 0 _first)
    message(STATUS "facecap: ${what} enabled (${_first} ${FEATURE_${name}_${_first}_VERSION}${FEATURE_${name}_VERSION})")
  else()
    message(STATUS "facecap: ${what} not supported (needs ${packages}; host build only)")
  endif()
  set(FACECAP_HAVE_${name} ${FEATURE_${name}_FOUND} CACHE INTERNAL "${what} in the host tools")
endfunction()
facecap_tool_feature(FFMPEG "video files" "libavformat-dev, libavcodec-dev, libswscale-dev"
                     libavformat libavcodec libswscale libavutil)
facecap_tool_feature(PNG "PNG frames" "libspng-dev" spng)

add_executable(facecap
  facecap/main.cpp
  facecap/progress.cpp
  facecap/cmd_adapt.cpp
  facecap/cmd_train.cpp
  facecap/cmd_markers.cpp
  facecap/cmd_track.cpp
  facecap/cmd_eval.cpp
  facecap/cmd_plot.cpp
  facecap/cmd_pick.cpp
  facecap/cmd_enrol.cpp
  facecap/cmd_replay.cpp
  facecap/cmd_export.cpp
  facecap/cmd_blend_calibrate.cpp
)
# A session facecapd recorded, read with the recorder's own readers (eval --session, export, replay, studio --session).
add_library(facecap_recorded_take STATIC facecap/session_input.cpp facecap/recorded_take.cpp)
target_link_libraries(facecap_recorded_take PUBLIC facecap_tool_common facecapd_tracking facecap::session ZLIB::ZLIB)
facecap_warnings(facecap_recorded_take)
# nlohmann-json (header only) writes the JSON outputs (eval) in every build, the cross build included.
find_package(nlohmann_json 3 CONFIG REQUIRED)
# facecap::session: `eval --session` and `replay` read a recorded session with the recorder's own readers; replay
# re-tracks it with the daemon's own tracking stage (facecapd_tracking).
target_link_libraries(facecap PRIVATE facecap_tool_common facecap_recorded_take facecap::tracker facecap::hal facecapd_tracking facecap::session
                                      CLI11::CLI11 nlohmann_json::nlohmann_json ZLIB::ZLIB)
target_compile_definitions(facecap PRIVATE FACECAP_DEFAULT_DATA="${FACECAP_DATA}" FACECAP_VERSION="${PROJECT_VERSION}")
facecap_warnings(facecap)

# Build artefact (issue 10): the generic multi-person model <build>/models/generic_imm.fcm, trained by this
# build's `facecap adapt` + `facecap train` on the IMM database's frontal images (types 1, 2, 5, 6: 32 people,
# their .asf landmarks, one person shape each, the bundle's shape = their mean) when FACECAP_DATA holds them.
# Never committed. `cmake --build <dir> --target generic_model`; the enrolment tests depend on it. Not in a
# cross build (the tool would run under the emulator for minutes; the board gets models from the host).
set(FACECAP_IMM_DIR "${FACECAP_DATA}/imm_face_db")
if(NOT CMAKE_CROSSCOMPILING AND EXISTS "${FACECAP_IMM_DIR}/01-1m.asf")
  file(GLOB _imm_frontal RELATIVE "${FACECAP_IMM_DIR}" "${FACECAP_IMM_DIR}/*-[1256][mf].asf")
  list(SORT _imm_frontal)
  list(TRANSFORM _imm_frontal REPLACE "\\.asf$" "")
  list(JOIN _imm_frontal "\n" _imm_list)
  set(_models "${CMAKE_BINARY_DIR}/models")
  file(MAKE_DIRECTORY "${_models}")
  file(CONFIGURE OUTPUT "${_models}/imm_frontal.txt" CONTENT "${_imm_list}\n")
  set(FACECAP_GENERIC_MODEL "${_models}/generic_imm.fcm" CACHE INTERNAL "the generic IMM bundle (build artefact)")
  add_custom_command(
    OUTPUT "${FACECAP_GENERIC_MODEL}"
    COMMAND ${CMAKE_COMMAND} -E rm -rf "${_models}/fit_imm"
    COMMAND ${CMAKE_COMMAND} -E env FACECAP_DATA=${FACECAP_DATA} $<TARGET_FILE:facecap> adapt
            --sequence "${FACECAP_IMM_DIR}" --list "${_models}/imm_frontal.txt" --out "${_models}/fit_imm" --no-overlays
    COMMAND ${CMAKE_COMMAND} -E env FACECAP_DATA=${FACECAP_DATA} $<TARGET_FILE:facecap> train
            --sequence "${FACECAP_IMM_DIR}" --fits "${_models}/fit_imm" --list "${_models}/imm_frontal.txt"
            --out "${FACECAP_GENERIC_MODEL}" --name generic_imm
    DEPENDS facecap "${_models}/imm_frontal.txt"
    COMMENT "Training the generic IMM model (models/generic_imm.fcm)"
    VERBATIM)
  add_custom_target(generic_model DEPENDS "${FACECAP_GENERIC_MODEL}")
else()
  unset(FACECAP_GENERIC_MODEL CACHE)
endif()

# `facecap calibrate` (host only): OpenCV's calib3d (libopencv-calib3d-dev), the one exception to core and
# imgproc, in this command alone: the unit never links it. Off for arm64 builds; absent, the command is absent.
option(FACECAP_WITH_CALIB3D "Build `facecap calibrate` where OpenCV calib3d is found (default OFF for arm64)"
       ${_host_libs_default})
if(FACECAP_WITH_CALIB3D AND NOT CMAKE_CROSSCOMPILING)
  find_library(FACECAP_OPENCV_CALIB3D_LIB opencv_calib3d)
  find_path(FACECAP_OPENCV_CALIB3D_INCLUDE opencv2/calib3d.hpp PATH_SUFFIXES opencv4)
endif()
if(FACECAP_OPENCV_CALIB3D_LIB AND FACECAP_OPENCV_CALIB3D_INCLUDE)
  add_library(facecap_lens_calibration STATIC facecap/lens_calibration.cpp)
  target_link_libraries(facecap_lens_calibration PUBLIC facecap::board facecap::opencv PRIVATE ${FACECAP_OPENCV_CALIB3D_LIB})
  facecap_warnings(facecap_lens_calibration)
  target_sources(facecap PRIVATE facecap/cmd_calibrate.cpp)
  target_link_libraries(facecap PRIVATE facecap_lens_calibration)
  target_compile_definitions(facecap PRIVATE FACECAP_HAVE_CALIB3D=1)
  set(FACECAP_HAVE_CALIB3D ON CACHE INTERNAL "facecap calibrate is built")
  message(STATUS "facecap: calibrate enabled (${FACECAP_OPENCV_CALIB3D_LIB})")
else()
  set(FACECAP_HAVE_CALIB3D OFF CACHE INTERNAL "facecap calibrate is built")
  message(STATUS "facecap: calibrate not built (needs libopencv-calib3d-dev, host build only)")
endif()

# `facecap studio` (browser tool, host only): Debian's cpp-httplib (libcpp-httplib-dev, a header plus a shared
# library built with OpenSSL/zlib/brotli support, so its pkg-config flags are used) and nlohmann-json. Without
# them the rest of the tool builds and the command is absent.
# FACECAP_BUILD_STUDIO=OFF leaves it out where no test of it runs (the trixie stage); OFF by default for arm64
# (above; the package test checks every unit binary's NEEDED entries).
option(FACECAP_BUILD_STUDIO "Build `facecap studio` where cpp-httplib is found (default OFF for arm64)" ${_host_libs_default})
if(FACECAP_BUILD_STUDIO AND NOT CMAKE_CROSSCOMPILING)
  pkg_check_modules(CPPHTTPLIB QUIET IMPORTED_TARGET cpp-httplib)
endif()
if(CPPHTTPLIB_FOUND AND nlohmann_json_FOUND)
  set(_studio_dir ${CMAKE_CURRENT_SOURCE_DIR}/facecap/studio)
  set(_studio_files index.html studio.js studio.css)
  list(TRANSFORM _studio_files PREPEND ${_studio_dir}/ OUTPUT_VARIABLE _studio_paths)
  add_custom_command(
    OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/studio_assets.cpp
    COMMAND ${CMAKE_COMMAND} -DOUT=${CMAKE_CURRENT_BINARY_DIR}/studio_assets.cpp -DDIR=${_studio_dir}
            "-DFILES=index.html\;studio.js\;studio.css" -P ${_studio_dir}/embed.cmake
    DEPENDS ${_studio_paths} ${_studio_dir}/embed.cmake
    COMMENT "Embedding the studio page")
  # The embedded page on its own (a target without dependencies, so generating it waits for nothing).
  add_library(facecap_studio_assets OBJECT ${CMAKE_CURRENT_BINARY_DIR}/studio_assets.cpp)
  # The studio's state and HTTP layer (no sockets): the command, tests/tools' API test and the fuzzer use it.
  add_library(facecap_studio STATIC facecap/studio_session.cpp facecap/studio_http.cpp)
  target_link_libraries(facecap_studio PUBLIC facecap_tool_common nlohmann_json::nlohmann_json facecap_studio_assets)
  facecap_warnings(facecap_studio)
  # Reading a tracked take to review (`--track`, `--session`): the studio gets it as plain data.
  add_library(facecap_studio_take STATIC facecap/studio_take.cpp)
  target_link_libraries(facecap_studio_take PUBLIC facecap_tool_common facecap_recorded_take)
  facecap_warnings(facecap_studio_take)
  target_sources(facecap PRIVATE facecap/cmd_studio.cpp)
  target_link_libraries(facecap PRIVATE facecap_studio facecap_studio_take PkgConfig::CPPHTTPLIB)
  target_compile_definitions(facecap PRIVATE FACECAP_HAVE_STUDIO=1)
  set(FACECAP_HAVE_STUDIO ON PARENT_SCOPE)
  set(FACECAP_HAVE_STUDIO ON CACHE INTERNAL "facecap studio is built")
  message(STATUS "facecap: studio enabled (cpp-httplib ${CPPHTTPLIB_VERSION})")
else()
  set(FACECAP_HAVE_STUDIO OFF CACHE INTERNAL "facecap studio is built")
  message(STATUS "facecap: studio not built (needs libcpp-httplib-dev and nlohmann-json3-dev, host build only)")
endif()
