#!/usr/bin/env bash
# The fuzz stage (issue 22): builds the libFuzzer targets (preset `fuzz`: clang 14, fuzzer+ASan+UBSan, only
# the code they reach) and runs each on a copy of its committed seed corpus (tests/fuzz/corpus/<target>)
# with a fixed seed and a fixed number of runs, so a result is repeatable. Any crash, leak, timeout or
# out-of-memory fails the stage and leaves the input as build/fuzz/artifacts/<target>/crash-*.
#   toolchain/run-fuzz.sh                 CI: the run counts below
#   toolchain/run-fuzz.sh SCALE [TARGET]  SCALE x the run counts (e.g. 50 for a long run), one target or all
set -euo pipefail
cd "$(dirname "$0")/.."
scale="${1:-1}"
only="${2:-}"
export FACECAP_DATA="${FACECAP_DATA:-$(cd .. && pwd)/shared/data}"

# target runs (CI). Every target of tests/fuzz/CMakeLists.txt is here (checked below). Targets that write
# files (recovery, board, y4m) or decode images run slower and get fewer runs; figures: docs/fuzzing.md.
TARGETS=(
  "fuzz_wfm 20000" "fuzz_gsa 20000" "fuzz_blend 20000" "fuzz_bundle 10000" "fuzz_landmarks 20000"
  "fuzz_y4m 10000" "fuzz_jpeg 10000" "fuzz_board 4000" "fuzz_packet 20000"
  "fuzz_control_server 20000" "fuzz_control_socket 20000" "fuzz_recovery 1000" "fuzz_studio_api 10000"
)

t0=$SECONDS
cmake --preset fuzz > /dev/null
cmake --build build/fuzz --target fuzz_targets
echo "[fuzz] built in $((SECONDS - t0)) s"
# The list above and the targets CMake defines must agree: no target is built and left out of the stage.
built=$(sed -n 's/^FACECAP_FUZZ_TARGETS:INTERNAL=//p' build/fuzz/CMakeCache.txt | tr ';' '\n' | sort)
listed=$(for entry in "${TARGETS[@]}"; do echo "${entry%% *}"; done | sort)
if [ "$built" != "$listed" ]; then
  echo "[fuzz] FAIL: targets built and targets run differ:"
  diff <(echo "$built") <(echo "$listed") || true
  exit 1
fi

out=build/fuzz/runs
for entry in "${TARGETS[@]}"; do
  read -r name runs <<< "$entry"
  [ -n "$only" ] && [ "$only" != "$name" ] && continue
  runs=$((runs * scale))
  # fuzz_studio_api opens a studio over two Talking Face frames: a data test (required where CI has the data).
  if [ "$name" = fuzz_studio_api ] && [ ! -d "$FACECAP_DATA/talking_face" ] && [ -z "${FACECAP_REQUIRE_DATA:-}" ]; then
    echo "[fuzz] $name skipped: FACECAP_DATA=$FACECAP_DATA has no talking_face/"
    continue
  fi
  t1=$SECONDS
  rm -rf "build/fuzz/artifacts/$name" "$out/$name"
  mkdir -p "$out/$name/corpus" "build/fuzz/artifacts/$name"
  cp tests/fuzz/corpus/"$name"/* "$out/$name/corpus/"
  if ! build/fuzz/bin/"$name" -seed=1 -runs="$runs" -reload=0 -max_len=8192 -timeout=20 -rss_limit_mb=2560 \
       -print_final_stats=1 -artifact_prefix="build/fuzz/artifacts/$name/" "$out/$name/corpus" \
       > "$out/$name/log" 2>&1; then
    tail -40 "$out/$name/log"
    echo "[fuzz] FAIL: $name (log: $out/$name/log, input: build/fuzz/artifacts/$name/)"
    exit 1
  fi
  execs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$out/$name/log" | grep -o '[0-9]*$' || echo "?")
  cov=$(grep -o 'cov: [0-9]*' "$out/$name/log" | tail -1 | grep -o '[0-9]*' || echo "?")
  ft=$(grep -o 'ft: [0-9]*' "$out/$name/log" | tail -1 | grep -o '[0-9]*' || echo "?")
  echo "[fuzz] $name: $execs runs, cov $cov edges, ft $ft features, $(ls "$out/$name/corpus" | wc -l) corpus inputs, $((SECONDS - t1)) s"
done
echo "[fuzz] all targets passed in $((SECONDS - t0)) s"
