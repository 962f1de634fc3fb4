# Tests of board/.
facecap_add_test(test_board_expand
  SOURCES test_expand.cpp
  LIBS facecap::board
  LABELS "unit;qemu")
