# hal: cameras, GPIO and clocks behind small interfaces, with simulated backends. Knows nothing of faces.
add_library(facecap_hal
  src/clock.cpp
  src/file_util.cpp
  src/image_io.cpp
  src/y4m.cpp
  src/camera.cpp
  src/pixel_convert.cpp
  src/sim_camera.cpp
  src/v4l2_camera.cpp
  src/v4l2_controls.cpp
  src/libcamera_camera.cpp
  src/gpio.cpp
  src/sim_gpio.cpp
  src/sim_timeline.cpp
  src/gpiod_gpio.cpp
  src/gpiod_chip.cpp
)
# The libgpiod seam: the v1 binding (bookworm's 1.6) or the v2 one (trixie's 2.x), by the version found.
if(LIBGPIODCXX_VERSION VERSION_GREATER_EQUAL 2)
  target_sources(facecap_hal PRIVATE src/gpiod_v2.cpp)
  set(FACECAP_GPIOD_API 2 CACHE INTERNAL "libgpiod C++ API built")
else()
  target_sources(facecap_hal PRIVATE src/gpiod_v1.cpp)
  set(FACECAP_GPIOD_API 1 CACHE INTERNAL "libgpiod C++ API built")
endif()
message(STATUS "facecap: libgpiod ${LIBGPIODCXX_VERSION} (API v${FACECAP_GPIOD_API}), libcamera ${LIBCAMERA_VERSION}")
add_library(facecap::hal ALIAS facecap_hal)
target_include_directories(facecap_hal PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(facecap_hal
  PUBLIC Threads::Threads facecap::opencv
  PRIVATE PkgConfig::LIBTURBOJPEG PkgConfig::LIBCAMERA PkgConfig::LIBGPIODCXX)
facecap_warnings(facecap_hal)
