# Tests of the host CLI in tools/.
add_test(NAME tools.cli_end_to_end
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/test_cli.sh $<TARGET_FILE:facecap> ${CMAKE_CURRENT_BINARY_DIR}/cli_work)
set_tests_properties(tools.cli_end_to_end PROPERTIES LABELS "data" ENVIRONMENT "FACECAP_DATA=${FACECAP_DATA}"
                     SKIP_REGULAR_EXPRESSION "SKIPPED:" FAIL_REGULAR_EXPRESSION "FAIL:")
facecap_test_needs(data facecap)
# pick + enrol (issue 10) with the generic IMM bundle (the generic_model artefact, built with the enrolment tests).
if(FACECAP_GENERIC_MODEL)
  add_test(NAME tools.pick_enrol
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/test_enrol_cli.sh $<TARGET_FILE:facecap> ${FACECAP_GENERIC_MODEL}
                   ${CMAKE_CURRENT_BINARY_DIR}/enrol_work)
  set_tests_properties(tools.pick_enrol PROPERTIES LABELS "data" ENVIRONMENT "FACECAP_DATA=${FACECAP_DATA}"
                       SKIP_REGULAR_EXPRESSION "SKIPPED:" FAIL_REGULAR_EXPRESSION "FAIL:")
endif()
# Man pages (help2man) and bash completion of both programs (issue 21); needs the man targets built.
if(FACECAP_HELP2MAN AND NOT CMAKE_CROSSCOMPILING)
  add_test(NAME tools.man_completion
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/test_man_completion.sh ${CMAKE_BINARY_DIR} ${CMAKE_SOURCE_DIR}
                   ${CMAKE_CURRENT_BINARY_DIR}/man_work)
  set_tests_properties(tools.man_completion PROPERTIES LABELS "unit" FAIL_REGULAR_EXPRESSION "FAIL:")
  foreach(_man man_facecap man_facecapd)
    if(TARGET ${_man})
      facecap_test_needs(unit ${_man})
    endif()
  endforeach()
endif()
# The picture test of the plots that tools.cli_end_to_end writes (eval --svg, plot --track): headless chromium.
if(NOT CMAKE_CROSSCOMPILING)
  set_tests_properties(tools.cli_end_to_end PROPERTIES FIXTURES_SETUP "tools_cli_plots;tools_cli_model")
  add_test(NAME tools.plot_picture
           COMMAND node ${CMAKE_CURRENT_SOURCE_DIR}/plot_picture.test.mjs ${CMAKE_CURRENT_BINARY_DIR}/plot_work
                   ${CMAKE_CURRENT_BINARY_DIR}/cli_work/plots/eval.svg ${CMAKE_CURRENT_BINARY_DIR}/cli_work/plots/plot.svg)
  set_tests_properties(tools.plot_picture PROPERTIES LABELS "data" FIXTURES_REQUIRED tools_cli_plots
                       SKIP_REGULAR_EXPRESSION "SKIPPED:" FAIL_REGULAR_EXPRESSION "FAIL:" TIMEOUT 300)
endif()
# The studio's HTTP layer without a server (issue 22: Host, Origin, token, content type, ranges, bad paths).
# Its take review on a take tracked by `facecap track` and by facecapd (host-sim) with the generic IMM bundle.
if(FACECAP_HAVE_STUDIO AND NOT CMAKE_CROSSCOMPILING)
  facecap_add_test(test_studio_api SOURCES test_studio_api.cpp LIBS facecap_studio facecap_studio_take LABELS "data")
  target_compile_definitions(test_studio_api PRIVATE
    FACECAP_CLI="$<TARGET_FILE:facecap>" FACECAP_FACECAPD="$<TARGET_FILE:facecapd>"
    FACECAP_GENERIC_MODEL="${FACECAP_GENERIC_MODEL}"
    FACECAP_STUDIO_TAKE_CACHE="${CMAKE_CURRENT_BINARY_DIR}/studio_take_fixture")
  add_dependencies(test_studio_api facecap facecapd)
  if(FACECAP_GENERIC_MODEL)
    add_dependencies(test_studio_api generic_model)
  endif()
endif()
# Video (FFmpeg) and PNG (libspng) inputs of the host tools (issue 21): PNGs written with libpng, videos with the
# ffmpeg CLI (Debian package ffmpeg), both from the Talking Face frames at run time (no media file committed).
if(NOT CMAKE_CROSSCOMPILING AND (FACECAP_HAVE_FFMPEG OR FACECAP_HAVE_PNG))
  find_package(PNG QUIET)
  find_program(FACECAP_FFMPEG_CLI ffmpeg)
  set(_ffmpeg_cli "${FACECAP_FFMPEG_CLI}")
  if(NOT FACECAP_FFMPEG_CLI)
    set(_ffmpeg_cli "")
  endif()
  if(PNG_FOUND)
    facecap_add_test(test_video_input SOURCES test_video_input.cpp LIBS facecap_tool_common PNG::PNG LABELS "data")
    target_compile_definitions(test_video_input PRIVATE FACECAP_FFMPEG_CLI="${_ffmpeg_cli}")
  endif()
  # track on MKV/MP4/PNG inputs against the JPEG run, and its overlays, with the bundle tools.cli_end_to_end trains.
  if(FACECAP_HAVE_FFMPEG AND FACECAP_HAVE_PNG)
    add_test(NAME tools.video_cli
             COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/test_video_cli.sh $<TARGET_FILE:facecap> ${CMAKE_CURRENT_BINARY_DIR}/cli_work/a.fcm
                     ${CMAKE_CURRENT_BINARY_DIR}/video_work)
    set_tests_properties(tools.video_cli PROPERTIES LABELS "data" ENVIRONMENT "FACECAP_DATA=${FACECAP_DATA}"
                         FIXTURES_REQUIRED tools_cli_model SKIP_REGULAR_EXPRESSION "SKIPPED:" FAIL_REGULAR_EXPRESSION "FAIL:")
  endif()
endif()
# `facecap calibrate` (issue 18): chessboards rendered with a known lens, recovered within tolerances (host only).
if(FACECAP_HAVE_CALIB3D AND NOT CMAKE_CROSSCOMPILING)
  facecap_add_test(test_lens_calibration SOURCES test_lens_calibration.cpp
                   LIBS facecap_lens_calibration facecap_tool_common facecap::hal LABELS "unit")
  target_include_directories(test_lens_calibration PRIVATE ${CMAKE_SOURCE_DIR}/tools/facecap)
  target_compile_definitions(test_lens_calibration PRIVATE FACECAP_CLI="$<TARGET_FILE:facecap>")
  add_dependencies(test_lens_calibration facecap)
endif()
