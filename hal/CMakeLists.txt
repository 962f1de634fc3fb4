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
  src/libcamera_camera.cpp
  src/gpio.cpp
  src/sim_gpio.cpp
  src/control_socket.cpp
  src/gpiod_gpio.cpp
  src/gpiod_v1.cpp
)
add_library(facecap::hal ALIAS facecap_hal)
target_include_directories(facecap_hal PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(facecap_hal
  PUBLIC Threads::Threads facecap::opencv
  PRIVATE PkgConfig::LIBTURBOJPEG PkgConfig::LIBCAMERA PkgConfig::LIBGPIODCXX)
facecap_warnings(facecap_hal)
