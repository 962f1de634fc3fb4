# YAML forms the reader resolves as PyYAML's safe_load: anchors, aliases, merge keys, flow style, quoting.
unit: {id: "fuzz \"seed\""}
camera: &cam
  backend: sim
  width: 0x2d0
  height: 576
  fps: 25.0
  pixel_format: 'grey'
  buffers: 0o4
  sim: {path: "${HOME}/frames", source: path, loop: no, pacing: asfast}
gpio:
  backend: sim
  button: {debounce_ms: 1_0, long_press_ms: 2000}
  sim: {script: "start@frame:0, stop@end", socket: ~}
calibration:
  <<: {enabled: false, convention: bouguet}
  width: 720
  height: 576
  fc: [1018.874, 1120.137]
  cc: [336.226, 248.765]
  alpha_c: 0
  kc: [-.inf, .nan, 1e-3, 0, 0]
