#!/usr/bin/env bash
# Runs a digest program twice and requires identical output: REFERENCE [args] vs. [RUNNER...] -- PROGRAM [args].
# Usage: compare-digests.sh REFERENCE_BIN [RUNNER ARGS...] -- TEST_BIN [PROGRAM ARGS...]
set -euo pipefail
ref="$1"; shift
runner=()
while [ $# -gt 0 ] && [ "$1" != "--" ]; do runner+=("$1"); shift; done
[ "${1:-}" = "--" ] || { echo "compare-digests: missing --" >&2; exit 2; }
shift
bin="$1"; shift
if [ ! -x "$ref" ]; then
  echo "compare-digests: reference binary $ref not found (build the host-asan preset first)" >&2
  exit 1
fi
a=$("$ref" "$@")
b=$("${runner[@]}" "$bin" "$@")
echo "reference: $a"
echo "under test: $b"
[ -n "$a" ] || { echo "compare-digests: empty digest" >&2; exit 1; }
if [ "$a" != "$b" ]; then echo "compare-digests: MISMATCH" >&2; exit 1; fi
echo "identical"
