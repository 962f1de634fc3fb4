# Tests of tracker/.
facecap_add_test(test_tracker_model
  SOURCES test_wfm.cpp test_gsa.cpp test_face_model.cpp test_projection.cpp test_init_spec.cpp
  LIBS facecap::tracker
  LABELS "unit;data;qemu")

facecap_add_test(test_tracker_blendshapes
  SOURCES test_blendshapes.cpp
  LIBS facecap::tracker
  LABELS "unit;data;qemu")

facecap_add_test(test_tracker_adapt
  SOURCES test_adapt.cpp test_landmarks.cpp
  LIBS facecap::tracker
  LABELS "data")

facecap_add_test(test_tracker_warp
  SOURCES test_normalized_face.cpp test_warp_lut.cpp test_warp.cpp test_warp_render.cpp test_warp_overlay.cpp
          warp_test_support.cpp
  LIBS facecap::tracker facecap::hal
  LABELS "unit;data;qemu")

# Bit-exactness of the fixed-point warp (scalar and NEON) between x86-64 and aarch64.
add_executable(warp_digest warp_digest.cpp warp_test_support.cpp)
target_link_libraries(warp_digest PRIVATE facecap::tracker facecap::hal)
target_include_directories(warp_digest PRIVATE ${CMAKE_SOURCE_DIR}/tests/common)
facecap_warnings(warp_digest)
facecap_add_bitexact_test(bitexact.warp_fixed warp_digest "${FACECAP_DATA}" 200)

# Virtual markers: one source, the synthetic tests (fast, also under qemu) and the Talking Face tests apart.
facecap_add_test(test_tracker_markers
  SOURCES test_markers.cpp
  LIBS facecap::tracker facecap::hal
  LABELS "unit;qemu")
facecap_add_test(test_tracker_markers_data
  SOURCES test_markers.cpp
  LIBS facecap::tracker facecap::hal
  LABELS "data")
target_compile_definitions(test_tracker_markers_data PRIVATE FACECAP_MARKERS_DATA_TESTS=1)

# Training and tracking on real Talking Face frames (one bundle trained per test process).
add_library(facecap_tracker_fixture STATIC tracker_fixture.cpp)
target_link_libraries(facecap_tracker_fixture PUBLIC facecap::tracker facecap::hal facecap_testmain)
facecap_warnings(facecap_tracker_fixture)
facecap_add_test(test_tracker_training
  SOURCES test_training.cpp
  LIBS facecap_tracker_fixture
  LABELS "data")
facecap_add_test(test_tracker_aaa
  SOURCES test_tracker.cpp
  LIBS facecap_tracker_fixture
  LABELS "data")

# Bit-exactness of the fixed-point tracker between x86-64 and aarch64: 50 tracked frames (best and scalar
# kernels). The native build trains the bundle and writes it where the cross build's run reads it.
add_executable(tracker_digest tracker_digest.cpp)
target_link_libraries(tracker_digest PRIVATE facecap_tracker_fixture)
if(NOT CMAKE_CROSSCOMPILING)
  target_compile_definitions(tracker_digest PRIVATE TRACKER_DIGEST_TRAINS=1)
  set(_tracker_digest_bundle "${CMAKE_BINARY_DIR}/tracker_digest_bundle.fcm")
else()
  set(_tracker_digest_bundle "${FACECAP_HOST_BUILD_DIR}/tracker_digest_bundle.fcm")
endif()
facecap_warnings(tracker_digest)
facecap_add_bitexact_test(bitexact.tracker_fixed tracker_digest "${FACECAP_DATA}" 50 "${_tracker_digest_bundle}")

# No heap allocation per tracked frame after warm-up (global operator new counted in this binary).
facecap_add_test(test_tracker_alloc
  SOURCES test_tracker_alloc.cpp
  LIBS facecap_tracker_fixture
  LABELS "data")

# Synthetic sequences with known parameters: yaw sweep -60..+60 and a head-mounted pinhole geometry (issue 5).
facecap_add_test(test_tracker_synthetic SOURCES test_synthetic.cpp LIBS facecap_tracker_fixture LABELS "data;slow")
facecap_add_test(test_tracker_sequence
  SOURCES test_tracker_sequence.cpp
  LIBS facecap_tracker_fixture
  LABELS "data;slow")

# Enrolment without landmarks (issue 10): frame picking and the first fit with the generic IMM bundle (the
# generic_model build artefact); the whole Talking Face enrolment measured apart (slow).
facecap_add_test(test_tracker_enrol
  SOURCES test_enrol.cpp
  LIBS facecap_tracker_fixture
  LABELS "data")
facecap_add_test(test_tracker_enrol_slow
  SOURCES test_enrol.cpp
  LIBS facecap_tracker_fixture
  LABELS "data;slow")
target_compile_definitions(test_tracker_enrol_slow PRIVATE FACECAP_ENROL_SLOW=1)
if(FACECAP_GENERIC_MODEL)
  foreach(_t test_tracker_enrol test_tracker_enrol_slow)
    target_compile_definitions(${_t} PRIVATE FACECAP_GENERIC_MODEL="${FACECAP_GENERIC_MODEL}")
    add_dependencies(${_t} generic_model)
  endforeach()
endif()
