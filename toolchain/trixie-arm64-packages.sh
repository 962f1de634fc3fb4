#!/usr/bin/env bash
# The arm64 packages for Debian 13 trixie (docs/daemon.md, "Packaging"): a cross build (toolchain/aarch64-linux-
# gnu.cmake, trixie's aarch64-linux-gnu-g++ 14) in a throwaway overlay over the cached trixie chroot, into which
# the arm64 multiarch -dev packages are downloaded (network; the cached chroot itself is never changed), the
# host's qemu-aarch64-static bound in for the toolchain file. Builds facecapd in BUILD_DIR (default
# build/trixie-arm64, tests and benchmarks off) and packages the unit there: BUILD_DIR/packages/facecap_*~deb13_arm64.deb
# (the host package on arm64 is toolchain/build-packages.sh's on the unit).
# usage: toolchain/trixie-arm64-packages.sh [BUILD_DIR]      (root or sudo)
set -euo pipefail
SRC="$(cd "$(dirname "$0")/.." && pwd)"
ARM64_DEV=(
  crossbuild-essential-arm64
  libopencv-core-dev:arm64 libopencv-imgproc-dev:arm64 libmodbus-dev:arm64 libgpiod-dev:arm64
  libcamera-dev:arm64 libturbojpeg0-dev:arm64 libsystemd-dev:arm64 zlib1g-dev:arm64 libyaml-cpp-dev:arm64
)

if [ "${FACECAP_ARM64_INNER:-}" = 1 ]; then
  tmp="$(mktemp -d /tmp/facecap-trixie-arm64-XXXXXX)"
  m="$tmp/merged"
  cleanup() { umount -R -l "$m" 2> /dev/null || true; rm -rf "$tmp"; }
  trap cleanup EXIT
  mkdir -p "$tmp/upper" "$tmp/work" "$m"
  mount -t overlay overlay -o "lowerdir=$FACECAP_ARM64_ROOT,upperdir=$tmp/upper,workdir=$tmp/work" "$m"
  mount -t proc proc "$m/proc"
  mount -t sysfs sysfs "$m/sys"
  mount --rbind /dev "$m/dev"
  mkdir -p "$m$SRC"
  mount --rbind "$SRC" "$m$SRC"
  touch "$m/usr/bin/qemu-aarch64-static"
  mount --bind "$(command -v qemu-aarch64-static)" "$m/usr/bin/qemu-aarch64-static"
  cp /etc/resolv.conf "$m/etc/resolv.conf"
  run() { chroot "$m" /usr/bin/env -i PATH=/usr/sbin:/usr/bin:/sbin:/bin LANG=C.UTF-8 DEBIAN_FRONTEND=noninteractive \
    CMAKE_BUILD_PARALLEL_LEVEL="${CMAKE_BUILD_PARALLEL_LEVEL:-2}" "$@"; }
  run dpkg --add-architecture arm64
  run apt-get update -q > /dev/null
  run apt-get install -y -q --no-install-recommends "${ARM64_DEV[@]}" > "$tmp/apt.log" 2>&1 ||
    { tail -30 "$tmp/apt.log" >&2; exit 1; }
  run sh -c 'cd "$0" && cmake -S . -B "$1" -G Ninja -DCMAKE_TOOLCHAIN_FILE=toolchain/aarch64-linux-gnu.cmake \
      -DCMAKE_BUILD_TYPE=Release -DFACECAP_BUILD_TESTS=OFF -DFACECAP_BUILD_BENCH=OFF > "$1.configure.log" &&
    cmake --build "$1" --target facecapd && cd "$1" && cpack -G DEB -D CPACK_COMPONENTS_ALL=unit' "$SRC" "$FACECAP_ARM64_BUILD"
  exit 0
fi

B="${1:-build/trixie-arm64}"
mkdir -p "$B"
B="$(cd "$B" && pwd)"
case "$B" in "$SRC"/*) ;; *) echo "$0: $B must be inside $SRC" >&2; exit 2 ;; esac
ROOT="$("$SRC/toolchain/trixie-chroot.sh")"
SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
$SUDO env FACECAP_ARM64_INNER=1 FACECAP_ARM64_ROOT="$ROOT" FACECAP_ARM64_BUILD="$B" \
  CMAKE_BUILD_PARALLEL_LEVEL="${CMAKE_BUILD_PARALLEL_LEVEL:-2}" unshare --mount --propagation private -- "$0"
ls -1 "$B"/packages/*.deb
