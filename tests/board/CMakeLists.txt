# Tests of board/.
facecap_add_test(test_board_expand
  SOURCES test_expand.cpp
  LIBS facecap::board
  LABELS "unit;qemu")
facecap_add_test(test_board_config
  SOURCES test_board_config.cpp
  LIBS facecap::board
  LABELS "unit;data;platform")
facecap_add_test(test_board_calibration
  SOURCES test_calibration.cpp
  LIBS facecap::board
  LABELS "unit;qemu")
# Compares with PyYAML (/usr/bin/python3 with python3-yaml, toolchain/install-deps.sh).
facecap_add_test(test_board_yaml
  SOURCES test_board_yaml.cpp
  LIBS facecap::board
  LABELS "unit")
