# tracker: the face model, warping, texture models and the tracker. No hardware, no I/O beyond files.
add_library(facecap_tracker
  src/line_reader.cpp
  src/candide_model.cpp
  src/gsa.cpp
  src/face_model.cpp
  src/normalized_face.cpp
  src/bary_lut.cpp
  src/warp_float.cpp
  src/warp_fixed.cpp
  src/warp_neon.cpp
  src/render.cpp
  src/overlay.cpp
  src/landmarks.cpp
  src/error_measure.cpp
  src/adapt.cpp
  src/texture_model.cpp
  src/training.cpp
  src/quantized.cpp
  src/bundle.cpp
  src/markers_criteria.cpp
  src/markers.cpp
  src/tracker.cpp
  src/tracker_float.cpp
  src/tracker_fixed.cpp
  src/fixed_dot.cpp
  src/kernels.cpp
  src/span_warp.cpp
  src/triangle_warp.cpp
  src/smoothing.cpp
  src/view_policy.cpp
  src/enrol.cpp
  src/pick.cpp
  src/model_name.cpp
  src/init_spec.cpp
  src/blendshapes.cpp
)
add_library(facecap::tracker ALIAS facecap_tracker)
target_include_directories(facecap_tracker PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(facecap_tracker PUBLIC facecap::common Eigen3::Eigen facecap::opencv PRIVATE ZLIB::ZLIB)
facecap_warnings(facecap_tracker)
