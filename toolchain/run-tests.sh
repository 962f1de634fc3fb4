#!/usr/bin/env bash
# All tests: installs dependencies, then builds and tests host-asan (every test but the slow data runs,
# natively with ASan+UBSan), the fuzz stage (every libFuzzer target, fixed seed and run count:
# toolchain/run-fuzz.sh), host-release (the 'slow' data runs, natively at full speed), aarch64-release
# (the 'qemu' subset, with every bit-exactness test, as ARM code under qemu-aarch64-static) and trixie (the
# Debian 13 chroot, made on first use: `unit`, `trixie` and the daemon's tests built with GCC 14 against
# libcamera 0.4 and libgpiod 2; toolchain/run-trixie-tests.sh). Logs each stage's time.
set -euo pipefail
cd "$(dirname "$0")/.."

source toolchain/stage.sh

export FACECAP_DATA="${FACECAP_DATA:-$(cd .. && pwd)/shared/data}"
# Where the shared data exists, tests that need it must run: a missing file is then a failure, not a skip.
if [ -d "$FACECAP_DATA" ]; then
  export FACECAP_REQUIRE_DATA=1
  echo "FACECAP_DATA=$FACECAP_DATA (required)"
else
  echo "FACECAP_DATA=$FACECAP_DATA is absent: data tests will be skipped"
fi
export CTEST_PARALLEL_LEVEL="${CTEST_PARALLEL_LEVEL:-2}"
# ccache (installed by install-deps) for every build of the stages: a second run, or a tree whose files
# another clone already compiled, builds from the cache. Paths are made relative to the tree's parent.
export CMAKE_C_COMPILER_LAUNCHER="${CMAKE_C_COMPILER_LAUNCHER:-ccache}"
export CMAKE_CXX_COMPILER_LAUNCHER="${CMAKE_CXX_COMPILER_LAUNCHER:-ccache}"
export CCACHE_BASEDIR="${CCACHE_BASEDIR:-$(cd .. && pwd)}"
export CMAKE_BUILD_PARALLEL_LEVEL="${CMAKE_BUILD_PARALLEL_LEVEL:-2}"

total0=$SECONDS
stage install-deps ./toolchain/install-deps.sh
stage host-asan cmake --workflow --preset host-asan
stage fuzz ./toolchain/run-fuzz.sh
stage host-release-slow cmake --workflow --preset host-release-slow
stage aarch64-release cmake --workflow --preset aarch64-release
stage trixie ./toolchain/run-trixie-tests.sh
echo "==== all stages passed in $((SECONDS - total0)) s"
