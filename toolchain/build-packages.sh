#!/usr/bin/env bash
# Builds the facecap packages natively, against this machine's own libraries: on a Raspberry Pi this gives a
# facecap that matches the Pi's libcamera (Raspberry Pi OS ships its own libcamera, not Debian's; docs/daemon.md,
# "Packaging"). Configures BUILD_DIR (default build/package: Release, no tests, no benchmarks), builds facecapd,
# facecap and their man pages, and runs cpack: BUILD_DIR/packages/facecap_*.deb and facecap-host_*.deb, with
# Depends from dpkg-shlibdeps. --install-deps first installs the build dependencies with apt-get (sudo).
# usage: toolchain/build-packages.sh [--install-deps] [BUILD_DIR]
set -euo pipefail
cd "$(dirname "$0")/.."

BUILD_DEPS=(
  build-essential cmake ninja-build pkg-config dpkg-dev file help2man
  libeigen3-dev libopencv-core-dev libopencv-imgproc-dev libcli11-dev nlohmann-json3-dev
  libmodbus-dev libgpiod-dev libcamera-dev libturbojpeg0-dev libsystemd-dev zlib1g-dev libyaml-cpp-dev
)
if [ "${1:-}" = --install-deps ]; then
  shift
  SUDO=""
  if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
  $SUDO apt-get install -y --no-install-recommends "${BUILD_DEPS[@]}"
fi
B="${1:-build/package}"

cmake -S . -B "$B" -G Ninja -DCMAKE_BUILD_TYPE=Release -DFACECAP_BUILD_TESTS=OFF -DFACECAP_BUILD_BENCH=OFF
targets=(facecapd facecap)
if command -v help2man > /dev/null; then targets+=(man_facecapd man_facecap); fi
cmake --build "$B" --target "${targets[@]}"
(cd "$B" && cpack -G DEB)
ls -1 "$B"/packages/*.deb
