# Compute Module 4 (BCM2711) on a carrier such as the CM4 IO board, in the head-mounted unit.
#
# Camera: a mono global-shutter sensor (e.g. OV9281) on CAM1, driven through V4L2 directly (unicam,
# dtoverlay=ov9281,cam1 in config.txt); mono CSI sensors give Y10P (10-bit packed), unpacked to 8 bits.
# List the formats with `v4l2-ctl -d /dev/video0 --list-formats-ext`.
# Wiring (BCM numbering = gpiochip0 line offsets):
#   button  GPIO22 (IO-board header pin 15) to GND, internal pull-up, pressed = low
#   LED     GPIO23 (header pin 16) -> 330 ohm -> LED -> GND, lit = high
# RS-485 for Modbus RTU on UART3 (dtoverlay=uart3: TXD GPIO4, RXD GPIO5); check the device name with
# `ls -l /dev/ttyAMA*` (the number follows the order the UARTs are enabled in).
unit:
  id: cm4-0
camera:
  backend: v4l2
  device: /dev/video0
  width: 640
  # OV9281 binned mode
  height: 400
  fps: 60
  pixel_format: y10p
  buffers: 4
gpio:
  backend: gpiod
  chip: pinctrl-bcm2711
  chip_lines: 58
  button:
    line: 22
    active_low: true
    bias: pull-up
    debounce_ms: 30
  led:
    line: 23
    active_low: false
calibration:
  # set true once this unit has a calibration (calibration.file: ...yaml)
  enabled: false
model:
  path: /var/lib/facecap/models/default.fcm
downstream:
  modbus:
    enabled: false
    host: "192.168.1.10"
    port: 502
  rtu:
    enabled: true
    device: /dev/ttyAMA1
    baud: 115200
    parity: even
    rate_hz: 25
  udp:
    enabled: false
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
