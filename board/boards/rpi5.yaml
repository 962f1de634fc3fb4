# Raspberry Pi 5 (BCM2712 with the RP1 I/O chip).
#
# NOTE: the Pi 5's camera pipeline (PiSP) is not in Debian bookworm's libcamera 0.0.3. Install
# Raspberry Pi's own libcamera build (raspberrypi/libcamera, packaged in the Raspberry Pi OS archive)
# before using the libcamera backend here; the version-dependent calls sit behind
# hal/include/facecap/hal/internal/libcamera_compat.hpp. Until then a UVC camera works:
# --set camera.backend=v4l2 --set camera.device=/dev/video0 --set camera.pixel_format=mjpeg
#
# Wiring (40-pin header; the header GPIOs are lines of the RP1 chip, labelled pinctrl-rp1; it is
# gpiochip4 on 6.1 kernels and gpiochip0 from 6.6):
#   button  GPIO17 (pin 11) to GND (pin 9), internal pull-up, pressed = low
#   LED     GPIO27 (pin 13) -> 330 ohm -> LED -> GND (pin 14), lit = high
unit:
  id: rpi5-0
camera:
  backend: libcamera
  device: ""
  width: 640
  height: 480
  fps: 60
  pixel_format: yuv420
  buffers: 4
gpio:
  backend: gpiod
  chip: pinctrl-rp1
  # RP1 bank 0: GPIO0..53 (0..27 on the header)
  chip_lines: 54
  button:
    line: 17
    active_low: true
    bias: pull-up
    debounce_ms: 30
  led:
    line: 27
    active_low: false
calibration:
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
