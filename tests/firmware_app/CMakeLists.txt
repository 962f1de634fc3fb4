# Tests of firmware_app/ (facecapd).
facecap_add_test(test_session_state SOURCES test_session_state_machine.cpp LIBS facecap::session LABELS "unit;qemu")
facecap_add_test(test_session_latency SOURCES test_session_latency.cpp LIBS facecap::session LABELS "unit;qemu")
facecap_add_test(test_recorder SOURCES test_recorder.cpp LIBS facecap::session LABELS "unit;qemu")
facecap_add_test(test_recorder_recovery SOURCES test_recorder_recovery.cpp LIBS facecap::session LABELS "unit;qemu")
