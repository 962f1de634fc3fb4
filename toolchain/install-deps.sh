#!/usr/bin/env bash
# Installs everything facecap needs to build and test natively and for aarch64 (Debian 12). Idempotent.
set -euo pipefail

# libyaml-cpp-dev is not Multi-Arch: same in Debian 12, so the arm64 build uses its headers with the arm64
# runtime library (libyaml-cpp0.7:arm64; toolchain/cmake/FacecapDeps.cmake). python3-yaml: the board-file
# test compares facecap's reading with PyYAML's. clang-14 + libclang-rt-14-dev: the libFuzzer targets
# (stage fuzz, toolchain/run-fuzz.sh).
# python3-serial(-asyncio): pymodbus 3.0's server module imports them (Debian only recommends them).
# libavformat/libavcodec/libswscale/libavutil-dev and libspng-dev: video files and PNG frames in the host tools only
# (never arm64: the cross build and the unit's package leave them out); ffmpeg (the CLI) and libpng-dev: their tests
# make the videos and PNGs they read. libopencv-calib3d-dev: `facecap calibrate` only (host).
NATIVE=(
  build-essential cmake ninja-build pkg-config git ca-certificates ccache debootstrap
  libeigen3-dev libopencv-core-dev libopencv-imgproc-dev
  libgtest-dev libgmock-dev libbenchmark-dev libcli11-dev
  libmodbus-dev libgpiod-dev libcamera-dev libturbojpeg0-dev libsystemd-dev zlib1g-dev
  g++-aarch64-linux-gnu qemu-user-static
  mbpoll python3-pymodbus python3-serial python3-serial-asyncio socat valgrind dpkg-dev file rsync
  libcpp-httplib-dev nlohmann-json3-dev chromium help2man man-db
  libyaml-cpp-dev python3-yaml
  clang-14 libclang-rt-14-dev
  libavformat-dev libavcodec-dev libswscale-dev libavutil-dev libspng-dev ffmpeg libpng-dev
  libopencv-calib3d-dev
)
ARM64=(
  libopencv-core-dev:arm64 libopencv-imgproc-dev:arm64
  libgtest-dev:arm64 libgmock-dev:arm64 libbenchmark-dev:arm64
  libmodbus-dev:arm64 libgpiod-dev:arm64 libcamera-dev:arm64
  libturbojpeg0-dev:arm64 libsystemd-dev:arm64 zlib1g-dev:arm64
  libyaml-cpp0.7:arm64
)

SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi

missing=()
if ! dpkg --print-foreign-architectures | grep -qx arm64; then
  echo "[install-deps] adding the arm64 architecture"
  $SUDO dpkg --add-architecture arm64
  missing=(all)
fi
for p in "${NATIVE[@]}" "${ARM64[@]}"; do
  if ! dpkg-query -W -f='${Status}\n' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "[install-deps] all packages present"
else
  echo "[install-deps] installing: ${missing[*]}"
  export DEBIAN_FRONTEND=noninteractive
  $SUDO apt-get update -q
  $SUDO apt-get install -y -q --no-install-recommends "${NATIVE[@]}" "${ARM64[@]}"
  echo "[install-deps] done"
fi

# The studio browser test drives Debian's chromium with playwright-core from npm (tests/studio, locked by
# package-lock.json). Node.js itself: the machine's, else Debian's nodejs + npm.
if ! command -v npm > /dev/null; then
  $SUDO apt-get install -y -q --no-install-recommends nodejs npm
fi
studio_dir="$(cd "$(dirname "$0")/.." && pwd)/tests/studio"
if ! cmp -s "$studio_dir/package-lock.json" "$studio_dir/node_modules/.facecap-lock" 2> /dev/null; then
  echo "[install-deps] npm ci in tests/studio"
  (cd "$studio_dir" && npm ci --no-audit --no-fund && cp package-lock.json node_modules/.facecap-lock)
fi
