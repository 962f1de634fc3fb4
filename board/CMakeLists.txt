# board: board files (YAML) that choose and configure the HAL backends, and camera calibration.
add_library(facecap_board
  src/expand.cpp
  src/config.cpp
  src/yaml_reader.cpp
  src/calibration.cpp
  src/factory.cpp
  src/camera_controls.cpp
)
add_library(facecap::board ALIAS facecap_board)
target_include_directories(facecap_board PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(facecap_board PUBLIC facecap::hal facecap::opencv PRIVATE facecap::yaml_cpp)
target_compile_definitions(facecap_board PRIVATE FACECAP_DEFAULT_DATA="${FACECAP_DATA}"
                                                 FACECAP_BOARD_DIR="${CMAKE_CURRENT_SOURCE_DIR}/boards")
facecap_warnings(facecap_board)
