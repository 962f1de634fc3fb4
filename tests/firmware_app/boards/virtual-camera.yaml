# The trixie stage's board (tests/firmware_app/test_facecapd_libcamera.cpp): libcamera's virtual camera,
# whose configuration the test writes (Talking Face frames as DIR/0.jpg, 1.jpg, ...), and the sim button.
unit:
  id: virtual-cam
camera:
  backend: libcamera
  device: Virtual0
  width: 720
  height: 576
  fps: 25
  pixel_format: nv12
  buffers: 4
  # the virtual camera shows each image 4 times and completes a request as soon as it is queued:
  # keep one frame in 4, and queue requests at 4 x 25 per second
  frame_step: 4
  paced: true
  # end of stream after the 500 frames of the take
  max_frames: 500
gpio:
  backend: sim
  sim:
    script: "start@frame:0, stop@end"
    socket: "${XDG_RUNTIME_DIR:-/tmp}/facecap-virtual-cam.sock"
model:
  path: "${FACECAP_DATA}/../models/talking_face.fcm"
models:
  dir: "${FACECAP_DATA}/../models"
downstream:
  modbus:
    enabled: false
  udp:
    enabled: false
control:
  modbus:
    enabled: false
sessions:
  dir: "${FACECAP_SESSIONS:-/tmp/facecap-sessions}"
record:
  frames: none
