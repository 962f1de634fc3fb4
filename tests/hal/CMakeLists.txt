# Tests of hal/.
facecap_add_test(test_hal_clock
  SOURCES test_clock.cpp
  LIBS facecap::hal
  LABELS "unit;qemu")
facecap_add_test(test_hal_image_io
  SOURCES test_image_io.cpp
  LIBS facecap::hal PkgConfig::LIBTURBOJPEG
  LABELS "unit;data;qemu")
