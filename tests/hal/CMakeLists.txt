# Tests of hal/.
facecap_add_test(test_hal_clock
  SOURCES test_clock.cpp
  LIBS facecap::hal
  LABELS "unit;qemu")
facecap_add_test(test_hal_image_io
  SOURCES test_image_io.cpp
  LIBS facecap::hal PkgConfig::LIBTURBOJPEG
  LABELS "unit;data;qemu")
facecap_add_test(test_hal_sim_camera
  SOURCES test_sim_camera.cpp
  LIBS facecap::hal
  LABELS "unit;data;qemu")
facecap_add_test(test_hal_device_cameras
  SOURCES test_device_cameras.cpp
  LIBS facecap::hal
  LABELS "unit;data;qemu")
# Label platform: tests of code that differs with the platform's library versions (libgpiod v1/v2,
# libcamera 0.0.3/0.4, yaml-cpp 0.7/0.8); the trixie stage runs them again as arm64 code under qemu.
facecap_add_test(test_hal_gpio
  SOURCES test_gpio.cpp
  LIBS facecap::hal
  LABELS "unit;qemu;platform")
target_compile_definitions(test_hal_gpio PRIVATE FACECAP_GPIOD_API=${FACECAP_GPIOD_API})
facecap_add_test(test_hal_camera_controls
  SOURCES test_camera_controls.cpp
  LIBS facecap::hal
  LABELS "unit;qemu;platform")
# The libcamera backend against libcamera's virtual pipeline handler (libcamera >= 0.4: the trixie stage).
if(LIBCAMERA_VERSION VERSION_GREATER_EQUAL 0.4)
  facecap_add_test(test_hal_libcamera_virtual
    SOURCES test_libcamera_virtual.cpp
    LIBS facecap::hal PkgConfig::LIBCAMERA
    LABELS "trixie;data")
endif()
