# Tests of hal/.
facecap_add_test(test_hal_clock
  SOURCES test_clock.cpp
  LIBS facecap::hal
  LABELS "unit;qemu")
