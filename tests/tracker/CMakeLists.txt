# Tests of tracker/.
facecap_add_test(test_tracker_model
  SOURCES test_wfm.cpp test_gsa.cpp test_face_model.cpp
  LIBS facecap::tracker
  LABELS "unit;data;qemu")

facecap_add_test(test_tracker_adapt
  SOURCES test_adapt.cpp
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
facecap_warnings(warp_digest)
facecap_add_bitexact_test(bitexact.warp_fixed warp_digest "${FACECAP_DATA}" 200)
