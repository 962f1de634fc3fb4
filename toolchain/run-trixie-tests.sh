#!/usr/bin/env bash
# The trixie stage: builds facecap in the Debian 13 chroot (toolchain/trixie-chroot.sh, GCC 14, OpenCV 4.10,
# libcamera 0.4, libgpiod 2) in build/trixie-release and runs ctest there: every `unit` test, every test
# labelled `trixie` (tests that only make sense on trixie: the libcamera backend and facecapd against
# libcamera's virtual camera), and the daemon's end-to-end tests (Facecapd.*). Only what those tests run is
# built (the tests_unit and tests_trixie targets, test_facecapd_integration; no benchmarks, no studio).
# Logs each step's time.
set -euo pipefail
cd "$(dirname "$0")/.."

source toolchain/stage.sh
if [ ! -f /.facecap-bootstrapped ]; then
  # On a fresh machine this makes the chroot (debootstrap + packages); afterwards it only checks the stamp.
  stage trixie-chroot ./toolchain/trixie-chroot.sh
  exec ./toolchain/trixie-run.sh ./toolchain/run-trixie-tests.sh "$@"
fi

B=build/trixie-release
echo "[trixie] $(. /etc/os-release && echo "$PRETTY_NAME"), $(g++ --version | head -1)," \
  "libcamera $(pkg-config --modversion libcamera), libgpiod $(pkg-config --modversion libgpiodcxx)," \
  "FACECAP_DATA=$FACECAP_DATA${FACECAP_REQUIRE_DATA:+ (required)}"
stage trixie-configure cmake -S . -B "$B" -G Ninja -DCMAKE_BUILD_TYPE=Release -DFACECAP_BUILD_BENCH=OFF \
  -DFACECAP_BUILD_STUDIO=OFF -DCMAKE_SKIP_INSTALL_ALL_DEPENDENCY=ON -DFACECAP_DATA="$FACECAP_DATA"
stage trixie-build cmake --build "$B" --target tests_unit tests_trixie test_facecapd_integration
stage trixie-ctest-unit ctest --test-dir "$B" --output-on-failure --no-tests=error -L '^(unit|trixie)$' \
  --timeout 900
stage trixie-ctest-daemon ctest --test-dir "$B" --output-on-failure --no-tests=error -R '^Facecapd\.' \
  --timeout 900
ccache -s 2> /dev/null | grep -iE 'hits|misses' || true
