# tools: the host command line `facecap` (on CLI11).
add_executable(facecap
  facecap/main.cpp
  facecap/sequence.cpp
  facecap/outputs.cpp
  facecap/person_file.cpp
  facecap/cmd_adapt.cpp
  facecap/cmd_train.cpp
  facecap/cmd_markers.cpp
  facecap/cmd_track.cpp
  facecap/cmd_eval.cpp
)
target_link_libraries(facecap PRIVATE facecap::tracker facecap::hal CLI11::CLI11)
target_compile_definitions(facecap PRIVATE FACECAP_DEFAULT_DATA="${FACECAP_DATA}")
facecap_warnings(facecap)
