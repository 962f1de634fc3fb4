#!/usr/bin/env bash
# Pipeline benchmark (not a ctest): facecapd on host-sim with the sim camera paced at FPS on the system clock
# (real-time, drop-oldest), reporting drops, latency p50/p99 and peak resident memory (VmHWM) per run.
# usage: test_facecapd_bench.sh BUILD_DIR MODEL.fcm [FPS ...]   (default FPS: 120)
set -euo pipefail
build="$1" model="$2"; shift 2
rates=("$@"); [ ${#rates[@]} -gt 0 ] || rates=(120)
src="$(cd "$(dirname "$0")/../.." && pwd)"
out="$(mktemp -d "${TMPDIR:-/tmp}/facecapd_bench_XXXXXX")"
trap 'rm -rf "$out"' EXIT
printf "%-6s %-8s %-8s %-8s %-8s %-9s %-9s %-8s %s\n" fps frames tracked dropped cam_drop p50_ms p99_ms hwm_MiB load
for fps in "${rates[@]}"; do
  "$build/bin/facecapd" --board "$src/board/boards/host-sim.yaml" --set "model.path=$model" --sessions "$out/s$fps" \
    --set "camera.fps=$fps" --set "gpio.sim.socket=$out/sock" --set downstream.modbus.enabled=false \
    --set downstream.udp.enabled=true --set control.modbus.enabled=false 2> "$out/log$fps" ||
    { cat "$out/log$fps" >&2; exit 1; }
  /usr/bin/python3 - "$out/s$fps" "$fps" "$(cut -d' ' -f1 /proc/loadavg)" <<'PY'
import glob, json, sys
s = json.load(open(glob.glob(sys.argv[1] + "/*/summary.json")[0]))
print(f"{sys.argv[2]:<6} {s['frames_captured']:<8} {s['frames_tracked']:<8} {s['frames_dropped']:<8} "
      f"{int(s['camera_dropped']):<8} {s['latency_ms_p50']:<9} {s['latency_ms_p99']:<9} "
      f"{s['vm_hwm_kib'] / 1024:<8.1f} {sys.argv[3]}")
PY
done
