#!/usr/bin/env bash
# Executed instructions per tracked frame, by difference: facecap_track_count decodes LOADED frames and tracks the
# first N of them; running it at N = A and N = B and dividing the difference of the counts by B - A leaves out
# start-up, JPEG decoding and the landmark start fit.
#   x86-64:  valgrind --tool=callgrind (total Ir of the run)
#   aarch64: qemu-aarch64-static -singlestep -d exec,nochain (QEMU 7.2 has no plugin loader): with one guest
#            instruction per translation block and no chaining, the exec log has exactly one "Trace" line per
#            executed instruction; the log goes through a FIFO into a counter, never to disk.
# The aarch64 count is turned into a Cortex-A72 estimate at 1.5 GHz and IPC 1.
#
# Usage: count-instructions.sh x86|aarch64 BUILD_DIR BUNDLE [KIND] [A] [B]
#   KIND: fixed (default) | fixed-scalar | fixed-sse2 | fixed-neon | float | baseline;  A, B: tracked frames (default 2, 7).
#   BUNDLE: a model bundle (e.g. from `facecap train`); the aarch64 run must not train under emulation.
# Environment: FACECAP_DATA (default ../shared/data next to the checkout), QEMU (default qemu-aarch64-static),
#   FACECAP_AARCH64_CPU (default cortex-a72).
set -euo pipefail
arch="${1:?usage: count-instructions.sh x86|aarch64 BUILD_DIR BUNDLE [KIND] [A] [B]}"
build="${2:?build directory}"
bundle="${3:?model bundle}"
kind="${4:-fixed}"
a="${5:-2}"
b="${6:-7}"
here="$(cd "$(dirname "$0")" && pwd)"
export FACECAP_DATA="${FACECAP_DATA:-$(cd "$here/../.." && pwd)/shared/data}"
bin="$build/bin/facecap_track_count"
[ -x "$bin" ] || { echo "count-instructions: $bin not found (build target facecap_track_count)" >&2; exit 1; }
[ -f "$bundle" ] || { echo "count-instructions: bundle $bundle not found" >&2; exit 1; }
[ "$b" -gt "$a" ] || { echo "count-instructions: need B > A" >&2; exit 1; }
loaded="$b"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT

count_x86() {  # tracked -> instructions
  valgrind --tool=callgrind --callgrind-out-file="$tmp/cg.out" "$bin" "$kind" "$loaded" "$1" "$bundle" \
    >"$tmp/run.log" 2>"$tmp/vg.log" || { cat "$tmp/vg.log" >&2; exit 1; }
  sed -n 's/^summary: *//p' "$tmp/cg.out"
}

count_aarch64() {
  local qemu="${QEMU:-qemu-aarch64-static}" cpu="${FACECAP_AARCH64_CPU:-cortex-a72}"
  rm -f "$tmp/fifo"
  mkfifo "$tmp/fifo"
  grep -c '^Trace' <"$tmp/fifo" >"$tmp/count" &
  local counter=$!
  "$qemu" -cpu "$cpu" -singlestep -d exec,nochain -D "$tmp/fifo" "$bin" "$kind" "$loaded" "$1" "$bundle" \
    >"$tmp/run.log" 2>"$tmp/qemu.log" || { cat "$tmp/qemu.log" >&2; exit 1; }
  wait "$counter" || true
  cat "$tmp/count"
}

case "$arch" in
  x86|x86-64|x86_64) count=count_x86 ;;
  aarch64|arm64) count=count_aarch64 ;;
  *) echo "count-instructions: arch must be x86 or aarch64" >&2; exit 2 ;;
esac

ca=$($count "$a"); la=$(cat "$tmp/run.log")
cb=$($count "$b"); lb=$(cat "$tmp/run.log")
echo "run A: $la: $ca instructions"
echo "run B: $lb: $cb instructions"
ev_a=$(echo "$la" | sed -n 's/.*evaluations \([0-9]*\).*/\1/p')
ev_b=$(echo "$lb" | sed -n 's/.*evaluations \([0-9]*\).*/\1/p')
it_a=$(echo "$la" | sed -n 's/.*iterations \([0-9]*\).*/\1/p')
it_b=$(echo "$lb" | sed -n 's/.*iterations \([0-9]*\).*/\1/p')
awk -v ca="$ca" -v cb="$cb" -v a="$a" -v b="$b" -v ea="$ev_a" -v eb="$ev_b" -v ia="$it_a" -v ib="$it_b" \
    -v arch="$arch" -v kind="$kind" 'BEGIN {
  per = (cb - ca) / (b - a); ev = (eb - ea) / (b - a); it = (ib - ia) / (b - a);
  printf "%s %s: %.0f instructions per frame (frames %d..%d: %.2f iterations, %.2f evaluations per frame, %.0f per evaluation)\n",
         arch, kind, per, a, b - 1, it, ev, (ev > 0 ? per / ev : 0);
  if (arch == "aarch64" || arch == "arm64")
    printf "Cortex-A72 estimate at 1.5 GHz, IPC 1: %.3f ms per frame\n", per / 1.5e6;
}'
