#!/usr/bin/env bash
# The trixie stage: builds facecap in the Debian 13 chroot (toolchain/trixie-chroot.sh, GCC 14, OpenCV 4.10,
# libcamera 0.4, libgpiod 2) in build/trixie-release and runs ctest there: every `unit` test, every test
# labelled `trixie` (tests that only make sense on trixie: the libcamera backend and facecapd against
# libcamera's virtual camera), and the daemon's end-to-end tests (Facecapd.*). Only what those tests run is
# built (the tests_unit and tests_trixie targets, test_facecapd_integration; no benchmarks, no studio).
# Then: the HAL compiled against trixie-backports' libcamera; the arm64 cross build with its platform and
# bit-exactness tests under qemu and its package (dependencies resolved by apt for arm64); the amd64 packages
# installed in a throwaway overlay (toolchain/package-test.sh). Logs each step's time.
set -euo pipefail
cd "$(dirname "$0")/.."

source toolchain/stage.sh
if [ ! -f /.facecap-bootstrapped ]; then
  # On a fresh machine this makes the chroot (debootstrap + packages); afterwards it only checks the stamp.
  stage trixie-chroot ./toolchain/trixie-chroot.sh
  ./toolchain/trixie-run.sh ./toolchain/run-trixie-tests.sh "$@"
  # The amd64 packages installed in a throwaway overlay over the chroot (docs/daemon.md, "Packaging").
  stage trixie-package ./toolchain/package-test.sh build/trixie-release
  exit 0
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

# A newer libcamera (trixie-backports', unpacked by trixie-chroot.sh into /opt/libcamera-backports; Raspberry Pi
# OS ships its own, newer than Debian's): the HAL compiled against it with -Werror. Not linked or run: its
# runtime needs EGL and GLES, which the chroot does not have.
BPO=/opt/libcamera-backports/usr/lib/x86_64-linux-gnu/pkgconfig
echo "[trixie] the HAL against libcamera $(PKG_CONFIG_PATH="$BPO" pkg-config --modversion libcamera) (trixie-backports)"
stage trixie-libcamera-backports-configure env PKG_CONFIG_PATH="$BPO" cmake -S . -B build/trixie-libcamera-backports \
  -G Ninja -DCMAKE_BUILD_TYPE=Release -DFACECAP_BUILD_TESTS=OFF -DFACECAP_BUILD_BENCH=OFF -DFACECAP_BUILD_STUDIO=OFF
stage trixie-libcamera-backports-build cmake --build build/trixie-libcamera-backports --target facecap_hal

# The unit's architecture: the arm64 cross build with trixie's aarch64 GCC 14 against the arm64 multiarch
# libraries, its `platform` tests (libgpiod 2, libcamera 0.4, yaml-cpp 0.8) and bit-exactness digests
# (against the native trixie build above) under qemu-aarch64-static, and its packages. The host CLI `facecap` is
# left out: the unit package does not carry it, and the Debian 12 aarch64 stage builds and checks it.
A=build/trixie-aarch64
stage trixie-arm64-configure cmake -S . -B "$A" -G Ninja -DCMAKE_TOOLCHAIN_FILE=toolchain/aarch64-linux-gnu.cmake \
  -DCMAKE_BUILD_TYPE=Release -DFACECAP_BUILD_BENCH=OFF -DFACECAP_BUILD_STUDIO=OFF \
  -DCMAKE_SKIP_INSTALL_ALL_DEPENDENCY=ON -DFACECAP_DATA="$FACECAP_DATA" -DFACECAP_HOST_BUILD_DIR="$PWD/$B" \
  -DFACECAP_PKG_CONFIG_PREPEND=/opt/libcamera-arm64/usr/lib/aarch64-linux-gnu/pkgconfig
stage trixie-arm64-build cmake --build "$A" --target tests_platform tests_bitexact facecapd
stage trixie-arm64-ctest ctest --test-dir "$A" --output-on-failure --no-tests=error -L '^(platform|bitexact)$' \
  --timeout 900
# The arm64 unit package (Depends from trixie's dpkg-shlibdeps for arm64), and its dependencies resolved by apt
# for arm64 in the chroot.
stage trixie-arm64-package sh -c 'cmake --build "$0" --target man_facecapd > /dev/null &&
  cd "$0" && rm -rf packages && cpack -G DEB -D CPACK_COMPONENTS_ALL=unit > cpack.log' "$A"
deb="$(ls "$A"/packages/facecap_*_arm64.deb)"
echo "[trixie] $(basename "$deb") Depends: $(dpkg-deb -f "$deb" Depends)"
stage trixie-arm64-package-resolve apt-get install --simulate -q "$PWD/$deb"
ccache -s 2> /dev/null | grep -iE 'hits|misses' || true
