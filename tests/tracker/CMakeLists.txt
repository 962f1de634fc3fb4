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
  SOURCES test_normalized_face.cpp test_warp_lut.cpp warp_test_support.cpp
  LIBS facecap::tracker
  LABELS "unit;data;qemu")
