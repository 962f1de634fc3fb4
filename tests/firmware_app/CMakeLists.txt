# Tests of firmware_app/ (facecapd).
