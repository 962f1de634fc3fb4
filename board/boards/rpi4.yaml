# Raspberry Pi 4 Model B (BCM2711) on Raspberry Pi OS / Debian bookworm.
#
# Wiring (40-pin header, BCM numbering = gpiochip0 line offsets):
#   button  GPIO17 (pin 11) to GND (pin 9), internal pull-up, pressed = low
#   LED     GPIO27 (pin 13) -> 330 ohm -> LED -> GND (pin 14), lit = high
# Camera: a CSI-2 sensor on the camera connector through libcamera (bookworm's libcamera 0.0.3 runs
# the Pi 4's "rpi/vc4" pipeline). The ISP gives YUV420 whose Y plane is handed out without a copy.
unit:
  id: rpi4-0
camera:
  backend: libcamera
  # first camera; or its id from `cam -l`
  device: ""
  width: 640
  height: 480
  fps: 60
  pixel_format: yuv420
  buffers: 4
gpio:
  backend: gpiod
  # by label, so the chip number does not matter; gpiochip0 on the Pi 4
  chip: pinctrl-bcm2711
  # BCM2711 bank 0: GPIO0..57 (0..27 on the header)
  chip_lines: 58
  button:
    line: 17
    active_low: true
    bias: pull-up
    debounce_ms: 30
  led:
    line: 27
    active_low: false
calibration:
  # set true with this unit's own calibration (OpenCV YAML or inline fc/cc/kc)
  enabled: false
model:
  path: /var/lib/facecap/models/default.fcm
downstream:
  modbus:
    enabled: false
    host: "192.168.1.10"
    port: 502
  udp:
    enabled: true
    host: "192.168.1.10"
    port: 9750
control:
  modbus:
    enabled: true
    # every interface, so the studio's network reaches it; clients are admitted by control.modbus.allow,
    # by default loopback and the private and link-local ranges (127.0.0.0/8, 10.0.0.0/8, 172.16.0.0/12,
    # 192.168.0.0/16, 169.254.0.0/16). Narrow it to the studio's subnet:
    # allow: [ "192.168.1.0/24" ]
    bind: "0.0.0.0"
    port: 1502
sessions:
  dir: /var/lib/facecap/sessions
record:
  frames: none
