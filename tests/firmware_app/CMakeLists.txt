# Tests of firmware_app/ (facecapd).
# nlohmann-json (header only): the tests' receivers parse the packet schema (schema_decoder.hpp).
find_package(nlohmann_json 3 CONFIG REQUIRED)
facecap_add_test(test_session_state SOURCES test_session_state_machine.cpp LIBS facecap::session LABELS "unit;qemu")
facecap_add_test(test_session_latency SOURCES test_session_latency.cpp LIBS facecap::session LABELS "unit;qemu")
facecap_add_test(test_recorder SOURCES test_recorder.cpp LIBS facecap::session LABELS "unit;qemu")
facecap_add_test(test_recorder_recovery SOURCES test_recorder_recovery.cpp LIBS facecap::session LABELS "unit;qemu")
facecap_add_test(test_session_catalog SOURCES test_session_catalog.cpp LIBS facecap::session LABELS "unit;qemu")

# downstream (firmware_app/downstream): packet, senders, control server; peers are real processes on loopback.
facecap_add_test(test_downstream_packet
  SOURCES test_downstream_packet.cpp
  LIBS facecap::downstream
  LABELS "unit;qemu")
facecap_add_test(test_downstream_sender
  SOURCES test_downstream_sender.cpp
  LIBS facecap::downstream
  LABELS "unit;qemu")
facecap_add_test(test_downstream_schema
  SOURCES test_downstream_schema.cpp
  LIBS facecap::downstream PkgConfig::LIBMODBUS nlohmann_json::nlohmann_json
  LABELS "unit;qemu")
facecap_add_test(test_control_socket
  SOURCES test_control_socket.cpp child_process.cpp
  LIBS facecap::control
  LABELS "unit;qemu")
facecap_add_test(test_downstream_control
  SOURCES test_downstream_control.cpp
  LIBS facecap::downstream PkgConfig::LIBMODBUS
  LABELS "unit;qemu")
add_executable(facecap_test_modbus_peer modbus_peer.cpp)
target_link_libraries(facecap_test_modbus_peer PRIVATE PkgConfig::LIBMODBUS)
facecap_warnings(facecap_test_modbus_peer)
# Needs /usr/bin/python3 with pymodbus, mbpoll and socat (toolchain/install-deps.sh).
facecap_add_test(test_downstream_peers
  SOURCES test_downstream_peers.cpp child_process.cpp
  LIBS facecap::downstream PkgConfig::LIBMODBUS
  LABELS "unit;integration")
target_compile_definitions(test_downstream_peers PRIVATE
  FACECAP_MODBUS_PEER="$<TARGET_FILE:facecap_test_modbus_peer>")
add_dependencies(test_downstream_peers facecap_test_modbus_peer)

# facecapd (firmware_app/src): queues, controller, pipeline on virtual time; the daemon end to end on data.
facecap_add_test(test_facecapd_queue SOURCES test_facecapd_queue.cpp LIBS facecapd_core LABELS "unit;qemu")
facecap_add_test(test_facecapd_controller
  SOURCES test_facecapd_controller.cpp child_process.cpp
  LIBS facecapd_core
  LABELS "unit;qemu")
facecap_add_test(test_facecapd_pipeline
  SOURCES test_facecapd_pipeline.cpp child_process.cpp
  LIBS facecapd_core
  LABELS "unit;qemu")
# --check-config: the checks through the probe seam, and the HAL probes on this machine (no camera, no GPIO chip).
facecap_add_test(test_facecapd_check
  SOURCES test_facecapd_check.cpp child_process.cpp
  LIBS facecapd_core
  LABELS "unit")
facecap_add_test(test_facecapd_cli SOURCES test_facecapd_cli.cpp child_process.cpp LIBS facecap::hal LABELS "unit")
target_compile_definitions(test_facecapd_cli PRIVATE FACECAP_FACECAPD="$<TARGET_FILE:facecapd>" FACECAP_VERSION="${PROJECT_VERSION}")
add_dependencies(test_facecapd_cli facecapd)
# A model is trained once per build tree by the first test that needs it (about 2 s in release).
facecap_add_test(test_facecapd_integration
  SOURCES test_facecapd_integration.cpp child_process.cpp
  LIBS facecap::downstream facecap::control facecap::hal PkgConfig::LIBMODBUS nlohmann_json::nlohmann_json
  LABELS "data;slow")
target_compile_definitions(test_facecapd_integration PRIVATE
  FACECAP_FACECAPD="$<TARGET_FILE:facecapd>" FACECAP_CLI="$<TARGET_FILE:facecap>"
  FACECAP_TEST_MODEL_CACHE="${CMAKE_CURRENT_BINARY_DIR}/facecapd_test_model")
add_dependencies(test_facecapd_integration facecapd facecap)
facecap_test_needs("data;slow" facecapd facecap)
# The soak test (one long virtual-time take with peer, disk and control-client faults): the short run is
# labelled slow (the test command's release stage), the 100,000-frame run soak (left out; run by hand:
# docs/sessions.md "Soak test").
facecap_add_test(test_facecapd_soak
  SOURCES test_facecapd_soak.cpp child_process.cpp
  LIBS facecap::downstream facecap::control facecap::hal facecap::session PkgConfig::LIBMODBUS
       nlohmann_json::nlohmann_json
  LABELS "")
target_compile_definitions(test_facecapd_soak PRIVATE
  FACECAP_FACECAPD="$<TARGET_FILE:facecapd>" FACECAP_CLI="$<TARGET_FILE:facecap>"
  FACECAP_MODBUS_PEER="$<TARGET_FILE:facecap_test_modbus_peer>"
  FACECAP_TEST_MODEL_CACHE="${CMAKE_CURRENT_BINARY_DIR}/facecapd_test_model")
add_dependencies(test_facecapd_soak facecapd facecap facecap_test_modbus_peer)
set(_soak_labels_file "${CMAKE_CURRENT_BINARY_DIR}/test_facecapd_soak_runs.cmake")
file(WRITE "${_soak_labels_file}"
     "if(test_facecapd_soak_TESTS)\n"
     "  set_tests_properties(FacecapdSoak.ShortRun PROPERTIES LABELS \"data;slow\")\n"
     "  set_tests_properties(FacecapdSoak.HundredThousandFrames PROPERTIES LABELS \"data;soak\" TIMEOUT 7200)\n"
     "endif()\n")
set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES "${_soak_labels_file}")
# `facecap replay` of host-sim sessions (issue 21): the 500-frame take, a 50-frame one, drops, a row or a byte
# changed, no frames (label data: about 30 s under ASan, so in host-asan).
facecap_add_test(test_facecap_replay
  SOURCES test_facecap_replay.cpp child_process.cpp
  LIBS facecap::downstream facecap::control facecap::hal nlohmann_json::nlohmann_json
  LABELS "data")
target_compile_definitions(test_facecap_replay PRIVATE
  FACECAP_FACECAPD="$<TARGET_FILE:facecapd>" FACECAP_CLI="$<TARGET_FILE:facecap>"
  FACECAP_TEST_MODEL_CACHE="${CMAKE_CURRENT_BINARY_DIR}/facecapd_test_model")
add_dependencies(test_facecap_replay facecapd facecap)
# `facecap export` of host-sim sessions (issue 20): blendshape CSV, JSON, GSA, calibration beside the model.
find_package(nlohmann_json 3 CONFIG REQUIRED)
facecap_add_test(test_facecap_export
  SOURCES test_facecap_export.cpp child_process.cpp
  LIBS facecap::downstream facecap::control facecap::hal facecap::session facecap::tracker nlohmann_json::nlohmann_json
  LABELS "data")
target_compile_definitions(test_facecap_export PRIVATE
  FACECAP_FACECAPD="$<TARGET_FILE:facecapd>" FACECAP_CLI="$<TARGET_FILE:facecap>"
  FACECAP_TEST_MODEL_CACHE="${CMAKE_CURRENT_BINARY_DIR}/facecapd_test_model")
add_dependencies(test_facecap_export facecapd facecap)
# A lens-calibration take: chessboard frames through a training take, then `facecap calibrate --session` (issue 18).
if(FACECAP_HAVE_CALIB3D AND NOT CMAKE_CROSSCOMPILING)
  facecap_add_test(test_facecap_calibrate_take
    SOURCES test_facecap_calibrate_take.cpp child_process.cpp
    LIBS facecap::downstream facecap::control facecap::hal facecap::board nlohmann_json::nlohmann_json
    LABELS "data")
  target_compile_definitions(test_facecap_calibrate_take PRIVATE
    FACECAP_FACECAPD="$<TARGET_FILE:facecapd>" FACECAP_CLI="$<TARGET_FILE:facecap>"
    FACECAP_TEST_MODEL_CACHE="${CMAKE_CURRENT_BINARY_DIR}/facecapd_test_model")
  add_dependencies(test_facecap_calibrate_take facecapd facecap)
endif()
# What receivers get (issue 20): packet version 2 decoded through the take's schema by the documented
# decoder (UDP, a pymodbus server's log) against frames.csv; version 1 still read by its decoder (label data:
# two 40-frame virtual-time takes, host-asan).
facecap_add_test(test_facecapd_schema
  SOURCES test_facecapd_schema.cpp child_process.cpp
  LIBS facecap::downstream facecap::control facecap::hal facecap::session nlohmann_json::nlohmann_json
  LABELS "data")
target_compile_definitions(test_facecapd_schema PRIVATE
  FACECAP_FACECAPD="$<TARGET_FILE:facecapd>" FACECAP_CLI="$<TARGET_FILE:facecap>"
  FACECAP_TEST_MODEL_CACHE="${CMAKE_CURRENT_BINARY_DIR}/facecapd_test_model")
add_dependencies(test_facecapd_schema facecapd facecap)
# facecapd with camera.backend: libcamera against libcamera's virtual camera (libcamera >= 0.4: the trixie stage).
if(LIBCAMERA_VERSION VERSION_GREATER_EQUAL 0.4)
  facecap_add_test(test_facecapd_libcamera
    SOURCES test_facecapd_libcamera.cpp child_process.cpp
    LIBS facecapd_core facecap::hal PkgConfig::LIBCAMERA nlohmann_json::nlohmann_json
    LABELS "trixie;data")
  target_compile_definitions(test_facecapd_libcamera PRIVATE
    FACECAP_FACECAPD="$<TARGET_FILE:facecapd>" FACECAP_CLI="$<TARGET_FILE:facecap>"
    FACECAP_TEST_MODEL_CACHE="${CMAKE_CURRENT_BINARY_DIR}/facecapd_test_model")
  add_dependencies(test_facecapd_libcamera facecapd facecap)
  facecap_test_needs(trixie facecapd facecap)
endif()
# The Debian packages facecap and facecap-host from this tree (cpack on the built binaries, a few seconds). In the aarch64 build it is
# labelled qemu so the project's test command checks the arm64 package.
if(CMAKE_CROSSCOMPILING)
  set(_facecapd_package_labels "qemu;packaging")
else()
  set(_facecapd_package_labels "unit;packaging")
endif()
add_test(NAME facecapd.package_deb
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/test_facecapd_package.sh ${CMAKE_BINARY_DIR} ${FACECAP_DEB_ARCH}
                 ${CMAKE_CPACK_COMMAND} ${CMAKE_SOURCE_DIR} ${FACECAP_HAVE_STUDIO})
set_tests_properties(facecapd.package_deb PROPERTIES LABELS "${_facecapd_package_labels}" TIMEOUT 300)
facecap_test_needs("${_facecapd_package_labels}" facecapd facecap)
