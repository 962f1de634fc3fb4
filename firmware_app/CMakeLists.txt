# firmware_app: facecapd, the capture-unit daemon that wires tracker, hal and board together.
add_subdirectory(downstream)
add_subdirectory(session)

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
  src/daemon_config.cpp
  src/check_config.cpp
  src/transports.cpp
  src/commands.cpp
  src/daemon.cpp
  src/log.cpp
  src/notify.cpp
)
target_include_directories(facecapd_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(facecapd_core
  PUBLIC facecapd_tracking facecap::session facecap::downstream facecap::tracker facecap::hal facecap::board
  PRIVATE PkgConfig::LIBSYSTEMD)
facecap_warnings(facecapd_core)

add_executable(facecapd src/main.cpp)
target_link_libraries(facecapd PRIVATE facecapd_core CLI11::CLI11)
target_compile_definitions(facecapd PRIVATE FACECAP_VERSION="${PROJECT_VERSION}")
facecap_warnings(facecapd)

# ---- Installation and the Debian package (docs/daemon.md) ----
# Relative destinations are under /usr in the package. No model is shipped: models trained on the research
# data stay off the package; /var/lib/facecap/models is created empty.
install(TARGETS facecapd RUNTIME DESTINATION bin)
# The host CLI (train, track, eval on the unit) is defined later (tools/): install it from the top directory.
cmake_language(DEFER DIRECTORY ${CMAKE_SOURCE_DIR} CALL install TARGETS facecap RUNTIME DESTINATION bin)
install(FILES ${CMAKE_SOURCE_DIR}/board/boards/rpi4.yaml DESTINATION /etc/facecap RENAME board.yaml)
install(DIRECTORY ${CMAKE_SOURCE_DIR}/board/boards/ DESTINATION share/facecap/boards FILES_MATCHING PATTERN "*.yaml")
install(FILES systemd/facecapd.service DESTINATION /lib/systemd/system)
install(DIRECTORY DESTINATION /var/lib/facecap/models)
install(DIRECTORY DESTINATION /var/lib/facecap/sessions)
install(FILES ${CMAKE_SOURCE_DIR}/docs/daemon.md ${CMAKE_SOURCE_DIR}/docs/protocol.md ${CMAKE_SOURCE_DIR}/docs/sessions.md
              ${CMAKE_SOURCE_DIR}/docs/hal.md
        DESTINATION share/doc/facecap)

if(CMAKE_SYSTEM_PROCESSOR MATCHES "^(aarch64|arm64)$")
  set(FACECAP_DEB_ARCH arm64)
elseif(CMAKE_SYSTEM_PROCESSOR MATCHES "^(x86_64|AMD64|amd64)$")
  set(FACECAP_DEB_ARCH amd64)
else()
  set(FACECAP_DEB_ARCH ${CMAKE_SYSTEM_PROCESSOR})
endif()
set(FACECAP_DEB_ARCH ${FACECAP_DEB_ARCH} CACHE INTERNAL "Debian architecture of the package (tests check it)")
set(CPACK_GENERATOR "DEB")
set(CPACK_PACKAGE_NAME "facecap")
set(CPACK_PACKAGE_VERSION "${PROJECT_VERSION}")
set(CPACK_PACKAGE_VENDOR "facecap")
set(CPACK_PACKAGE_CONTACT "facecap maintainers <facecap@localhost>")
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY "marker-less facial motion capture unit daemon (facecapd) and host CLI")
set(CPACK_PACKAGE_DIRECTORY "${CMAKE_BINARY_DIR}/packages")
set(CPACK_PACKAGING_INSTALL_PREFIX "/usr")
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_DEBIAN_PACKAGE_ARCHITECTURE ${FACECAP_DEB_ARCH})
set(CPACK_DEBIAN_PACKAGE_SECTION "video")
# The runtime libraries of Debian 12 (bookworm) that the binaries link (same names on arm64 and amd64).
set(CPACK_DEBIAN_PACKAGE_DEPENDS
    "libc6 (>= 2.34), libstdc++6 (>= 12), libgcc-s1, libopencv-core406, libopencv-imgproc406, libmodbus5, libgpiod2, libcamera0.0.3, libturbojpeg0, libsystemd0, zlib1g, libyaml-cpp0.7")
set(CPACK_DEBIAN_PACKAGE_CONTROL_EXTRA
    "${CMAKE_CURRENT_SOURCE_DIR}/packaging/postinst;${CMAKE_CURRENT_SOURCE_DIR}/packaging/postrm;${CMAKE_CURRENT_SOURCE_DIR}/packaging/conffiles")
set(CPACK_DEBIAN_PACKAGE_CONTROL_STRICT_PERMISSION TRUE)
set(CPACK_STRIP_FILES ON)
include(CPack)
