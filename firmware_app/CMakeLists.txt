# firmware_app: facecapd, the capture-unit daemon that wires tracker, hal and board together.
add_subdirectory(downstream)
add_subdirectory(session)

# The daemon's pieces (queues, controller, pipeline, set-up) as a library, so tests can drive them.
add_library(facecapd_core STATIC
  src/frame_queue.cpp
  src/controller.cpp
  src/tracking_stage.cpp
  src/frame_writers.cpp
  src/pipeline.cpp
  src/daemon.cpp
  src/notify.cpp
)
target_include_directories(facecapd_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(facecapd_core
  PUBLIC facecap::session facecap::downstream facecap::tracker facecap::hal facecap::board
  PRIVATE PkgConfig::LIBSYSTEMD)
facecap_warnings(facecapd_core)

add_executable(facecapd src/main.cpp)
target_link_libraries(facecapd PRIVATE facecapd_core CLI11::CLI11)
facecap_warnings(facecapd)
