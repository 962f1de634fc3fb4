#!/usr/bin/env bash
# The main job: install dependencies, build host-release, train a Talking Face model into the build tree if
# none is there, run facecapd on the host-sim board (sim camera and button, local Modbus TCP and UDP
# receivers) and print the session summary. Idempotent: every run adds one session.
set -euo pipefail
cd "$(dirname "$0")/.."
root="$(pwd)"

source toolchain/stage.sh

export FACECAP_DATA="${FACECAP_DATA:-$(cd .. && pwd)/shared/data}"
if [ ! -f "$FACECAP_DATA/talking_face/images/franck_00000.jpg" ]; then
  echo "run-main: the Talking Face frames are not in $FACECAP_DATA/talking_face (set FACECAP_DATA)" >&2
  exit 1
fi
export CMAKE_BUILD_PARALLEL_LEVEL="${CMAKE_BUILD_PARALLEL_LEVEL:-2}"
# FACECAP_BUILD_DIR: another release build folder instead of the host-release preset's.
build="${FACECAP_BUILD_DIR:-$root/build/host-release}"
model="$build/models/talking_face.fcm"
sessions="$build/sessions"
work="$build/run-main"
python=/usr/bin/python3
modbus_port=5020   # host-sim.yaml: downstream.modbus.port
udp_port=9750      # host-sim.yaml: downstream.udp.port
control_port=1502  # host-sim.yaml: control.modbus.port

build_host_release() {
  if [ -n "${FACECAP_BUILD_DIR:-}" ]; then
    cmake -S . -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=Release > /dev/null
    cmake --build "$build" --target facecapd facecap
  else
    cmake --preset host-release > /dev/null
    cmake --build --preset host-release --target facecapd facecap
  fi
}

train_model() {
  if [ -f "$model" ] && "$build/bin/facecapd" --board board/boards/host-sim.yaml --set "model.path=$model" \
       --check-config > /dev/null 2>&1; then
    echo "model: $model is there (delete it to train again)"
    return
  fi
  mkdir -p "$build/models"
  rm -rf "$build/models/fit"
  "$build/bin/facecap" adapt --sequence "$FACECAP_DATA/talking_face" --frames 0:500:20 --out "$build/models/fit" \
    --no-overlays
  "$build/bin/facecap" train --sequence "$FACECAP_DATA/talking_face" --fits "$build/models/fit" --frames 0:500:20 \
    --out "$model" --name talking_face
}

port_busy() {  # tcp|udp PORT: true when something is bound to it on 127.0.0.1
  ! "$python" -c 'import socket, sys
s = socket.socket(socket.AF_INET, socket.SOCK_STREAM if sys.argv[1] == "tcp" else socket.SOCK_DGRAM)
s.bind(("127.0.0.1", int(sys.argv[2])))' "$1" "$2" 2> /dev/null
}

run_session() {
  mkdir -p "$work" "$sessions"
  rm -f "$work"/*.log "$work"/*.txt
  local pids=()
  trap 'for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done' RETURN

  # Modbus TCP downstream server: the downstream tests' pymodbus peer, logging every register write.
  modbus_receiver="none"
  if port_busy tcp "$modbus_port"; then
    echo "receiver: port $modbus_port is in use; the Modbus TCP packets go to whatever listens there"
    modbus_receiver="foreign"
  else
    "$python" tests/firmware_app/pymodbus_peer.py tcp --port "$modbus_port" --log "$work/modbus_writes.log" \
      --lifetime 300 > "$work/modbus_ready.txt" 2> "$work/modbus_peer.log" &
    pids+=($!)
    for _ in $(seq 100); do grep -q READY "$work/modbus_ready.txt" 2>/dev/null && break; sleep 0.1; done
    if grep -q READY "$work/modbus_ready.txt" 2>/dev/null; then
      modbus_receiver="pymodbus"
      echo "receiver: pymodbus server on 127.0.0.1:$modbus_port"
    else
      echo "receiver: the pymodbus server did not start ($(tail -n1 "$work/modbus_peer.log")); Modbus packets count as lost"
    fi
  fi

  # UDP receiver: checks length, magic, version and CRC of every datagram (docs/protocol.md).
  udp_receiver="none"
  if port_busy udp "$udp_port"; then
    echo "receiver: UDP port $udp_port is in use; the datagrams go to whatever listens there"
    udp_receiver="foreign"
  else
    "$python" - "$udp_port" "$work/udp_count.txt" > "$work/udp_ready.txt" 2> "$work/udp.log" <<'PY' &
import socket, struct, sys, zlib
sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 22)
sock.bind(("127.0.0.1", int(sys.argv[1])))
sock.settimeout(300)
print("READY", flush=True)
good = bad = 0
seqs = set()
try:
    while True:
        data = sock.recv(2048)
        ok = len(data) == 140 and struct.unpack_from(">IH", data, 0) == (0x46434150, 1) \
            and struct.unpack_from(">I", data, 136)[0] == zlib.crc32(data[:136])
        if ok:
            good += 1
            seqs.add(struct.unpack_from(">Q", data, 12)[0])
        else:
            bad += 1
        with open(sys.argv[2], "w") as f:
            f.write(f"{good} {bad} {len(seqs)}\n")
except socket.timeout:
    pass
PY
    pids+=($!)
    for _ in $(seq 50); do grep -q READY "$work/udp_ready.txt" 2>/dev/null && break; sleep 0.1; done
    udp_receiver="python"
    echo "receiver: UDP on 127.0.0.1:$udp_port"
  fi

  local before after
  before="$(ls "$sessions" 2>/dev/null | sort | tail -n1 || true)"
  echo "facecapd: 500 Talking Face frames at 25 fps on the system clock (about 20 s)"
  "$build/bin/facecapd" --board board/boards/host-sim.yaml --set "model.path=$model" --sessions "$sessions" \
    --set "gpio.sim.socket=$work/facecap-host-sim.sock" 2>&1 | tee "$work/facecapd.log"
  after="$(ls "$sessions" | sort | tail -n1)"
  if [ -z "$after" ] || [ "$after" = "$before" ]; then
    echo "run-main: facecapd wrote no new session" >&2
    return 1
  fi
  sleep 0.5  # the receivers log the last packets
  print_summary "$sessions/$after"
}

print_summary() {
  local dir="$1"
  local modbus_writes=0 udp_stats="0 0 0"
  [ -f "$work/modbus_writes.log" ] && modbus_writes="$(wc -l < "$work/modbus_writes.log")"
  [ -f "$work/udp_count.txt" ] && udp_stats="$(cat "$work/udp_count.txt")"
  "$python" - "$dir" "$modbus_receiver" "$modbus_writes" "$udp_receiver" "$udp_stats" <<'PY'
import json, sys
d, modbus_rx, modbus_writes, udp_rx, udp_stats = sys.argv[1:6]
s = json.load(open(d + "/summary.json"))
good, bad, distinct = (int(x) for x in udp_stats.split())
def ms(v):
    return "n/a" if v is None else f"{v:.2f} ms"
print()
print(f"session {s['session_id']} ({s['status']}): {d}")
print(f"  frames     captured {s['frames_captured']}, tracked {s['frames_tracked']}, lost {s['frames_lost']}, "
      f"recovering {s['frames_recovering']}, dropped {s['frames_dropped']}")
print(f"  fps        {s['fps']:.2f}")
print(f"  latency    capture -> packet handed to the transports: p50 {ms(s['latency_ms_p50'])}, "
      f"p99 {ms(s['latency_ms_p99'])} ({s['latency_samples']} samples)")
for name, c in s["transports"].items():
    if name == "modbus_tcp":
        peer = {"pymodbus": f"local pymodbus server logged {modbus_writes} register writes",
                "foreign": "another program listens on the port",
                "none": "no server listening: every packet is lost"}[modbus_rx]
    elif name == "udp":
        peer = {"python": f"local receiver got {good} valid datagrams ({distinct} frames), {bad} invalid",
                "foreign": "another program listens on the port",
                "none": "no receiver"}[udp_rx]
    else:
        peer = ""
    print(f"  {name:<10} sent {c['sent']}, lost {c['lost']}  ({peer})")
if "error_mean" in s:
    print(f"  error      points.yaml measure over {int(s['error_frames'])} frames with ground truth: "
          f"mean {s['error_mean']:.4f}, median {s['error_median']:.4f}, p90 {s['error_p90']:.4f}, "
          f"max {s['error_max']:.4f} (x inter-ocular distance)")
print(f"  memory     peak resident {s.get('vm_hwm_kib', 0) / 1024:.1f} MiB")
if s.get("error"):
    print(f"  recording error: {s['error']}")
PY
}

total0=$SECONDS
stage install-deps ./toolchain/install-deps.sh
stage build-host-release build_host_release
stage train-model train_model
stage facecapd run_session
echo "==== main job done in $((SECONDS - total0)) s"
