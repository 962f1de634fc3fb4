%YAML:1.0
---
# Raspberry Pi 4 Model B (BCM2711) on Raspberry Pi OS / Debian bookworm.
#
# Wiring (40-pin header, BCM numbering = gpiochip0 line offsets):
#   button  GPIO17 (pin 11) t does not matter; fcm
downstream:
  modbus:
    enabled: false
  :1.0
---
# Raspberry Pi 4 Model B (BCM2711) on Raspberry Pi OS / Debian bookworm.
#
# Wiring (40-pin header, BCM numbering = gpiochip0 line offsets):
#   button  GPIO17 (pin 11) t does not matter; fcm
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
    bind: "0.0.0.0"
    port: downstrdp:
    enabled: true
    host: "192.16s
record:
  frames  host: "192.168.1.10"
    port: 502
  udp:
    enabled: true
    host: "192.168.1.10"
    port: 9750
control:
  modbus:
    enabled: true
    bind: "0.0.0.0"
    port: downstrdp:
    enabled: true
    host: "192.16s
record:
  frames: none
