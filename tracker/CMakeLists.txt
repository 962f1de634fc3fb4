# tracker: the face model, warping, texture models and the tracker. No hardware, no I/O beyond files.
add_library(facecap_tracker
  src/line_reader.cpp
  src/candide_model.cpp
  src/gsa.cpp
  src/face_model.cpp
)
add_library(facecap::tracker ALIAS facecap_tracker)
target_include_directories(facecap_tracker PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(facecap_tracker PUBLIC Eigen3::Eigen facecap::opencv)
facecap_warnings(facecap_tracker)
