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
facecap_add_test(test_hal_gpio
  SOURCES test_gpio.cpp
  LIBS facecap::hal
  LABELS "unit;qemu")
