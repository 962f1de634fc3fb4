# firmware_app: facecapd, the capture-unit daemon that wires tracker, hal and board together.
add_subdirectory(downstream)
add_subdirectory(session)
add_subdirectory(control)

# The daemon's tracking stage and model store (tracker, take initialisation, live output, the manifest's model
# and tracker maps): also linked by the host's `facecap replay`, which re-tracks a recorded take with exactly
# this code. No device, no socket.
add_library(facecapd_tracking STATIC
  src/tracking_stage.cpp
  src/model_store.cpp
)
target_include_directories(facecapd_tracking PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(facecapd_tracking PUBLIC facecap::session facecap::downstream facecap::tracker)
facecap_warnings(facecapd_tracking)

# The daemon's pieces (queues, controller, pipeline, set-up) as a library, so tests can drive them.
add_library(facecapd_core STATIC
  src/frame_queue.cpp
  src/controller.cpp
  src/frame_writers.cpp
  src/pipeline.cpp
  src/tracking_worker.cpp
  src/clock_sync.cpp
  src/daemon_config.cpp
  src/check_config.cpp
  src/transports.cpp
  src/commands.cpp
  src/takes.cpp
  src/daemon.cpp
  src/log.cpp
  src/notify.cpp
)
target_include_directories(facecapd_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(facecapd_core
  PUBLIC facecapd_tracking facecap::session facecap::downstream facecap::control facecap::tracker facecap::hal
         facecap::board
  PRIVATE PkgConfig::LIBSYSTEMD)
facecap_warnings(facecapd_core)

add_executable(facecapd src/main.cpp)
target_link_libraries(facecapd PRIVATE facecapd_core CLI11::CLI11)
target_compile_definitions(facecapd PRIVATE FACECAP_VERSION="${PROJECT_VERSION}")
facecap_warnings(facecapd)

# ---- Installation and the Debian packages `facecap` (unit) and `facecap-host` (docs/daemon.md, "Packaging") ----
include(packaging/package.cmake)
