# host-sim: this computer as a capture unit. The sim camera plays the Talking Face sequence, the sim
# button presses start at the first frame and stop after the last, and a control socket lets a person
# or a test press the button: `echo press | socat - UNIX-CONNECT:/tmp/facecap-host-sim.sock`.
unit:
  id: host-sim
camera:
  backend: sim
  # Talking Face frames are 720x576 (PAL)
  width: 720
  height: 576
  # the rate the sequence was recorded at
  fps: 25
  pixel_format: grey
  buffers: 4
  sim:
    path: "${FACECAP_DATA}/talking_face/images"
    # 'synthetic': frames from the renderer the application plugs in
    source: path
    loop: false
    # 'asfast' replays as fast as the tracker consumes
    pacing: clock
gpio:
  backend: sim
  button:
    debounce_ms: 30
    # held this long while idle: a training take (sim script: "train@frame:0+2.5s")
    long_press_ms: 2000
  sim:
    script: "start@frame:0, stop@end"
    socket: "${XDG_RUNTIME_DIR:-/tmp}/facecap-host-sim.sock"
# The thesis' camera (Sony DCR-HC23E, 720x576, Table 2.1, Bouguet's toolbox, 1-based cc) as an example.
# The Talking Face video comes from another camera, so undistortion stays off here.
calibration:
  enabled: false
  convention: bouguet
  width: 720
  height: 576
  fc: [ 1018.874, 1120.137 ]
  cc: [ 336.226, 248.765 ]
  alpha_c: 0
  kc: [ -0.3681, 1.5805, -0.0003, -0.0031, 0 ]
model:
  path: "${FACECAP_DATA}/../models/talking_face.fcm"
# the model store (select with `select-model NAME` on the socket or SELECT_MODEL over Modbus)
models:
  dir: "${FACECAP_DATA}/../models"
downstream:
  modbus:
    enabled: true
    host: "127.0.0.1"
    # an unprivileged port for a local test server
    port: 5020
    base: 0
    unit_id: 1
    timeout_ms: 100
  udp:
    enabled: true
    host: "127.0.0.1"
    port: 9750
control:
  modbus:
    enabled: true
    bind: "127.0.0.1"
    port: 1502
    allow: [ "127.0.0.0/8" ]
sessions:
  dir: "${FACECAP_SESSIONS:-/tmp/facecap-sessions}"
record:
  frames: none
