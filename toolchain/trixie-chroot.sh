#!/usr/bin/env bash
# Creates (once) and prints the path of a cached Debian 13 trixie amd64 chroot with everything facecap needs
# to build and test there. Idempotent: the chroot is kept under /var/cache/facecap/trixie between runs; it is
# updated (apt-get install of the list) only when the package list below changes (stamp = its hash), and
# rebuilt from scratch only when it is missing or broken. Safe when two run at once (flock).
#   toolchain/trixie-chroot.sh            -> prints the chroot path
#   FACECAP_TRIXIE_ROOT=DIR to put it elsewhere.
set -euo pipefail

# THE package list of the trixie chroot (one array, add packages here; order does not matter).
TRIXIE_PACKAGES=(
  build-essential g++-14 cmake ninja-build pkg-config ccache git ca-certificates file
  libopencv-core-dev libopencv-imgproc-dev libeigen3-dev
  libcamera-dev libcamera-ipa libcamera-tools libcamera-v4l2
  libgpiod-dev libmodbus-dev libturbojpeg0-dev libsystemd-dev zlib1g-dev
  libgtest-dev libgmock-dev libbenchmark-dev libcli11-dev
  libyaml-cpp-dev liblo-dev liblo-tools libcpp-httplib-dev nlohmann-json3-dev
  python3 python3-pymodbus python3-serial python3-yaml mbpoll socat rsync
  dpkg-dev debhelper fakeroot udev systemd help2man
  # The arm64 cross build (the Pi's architecture; tests under the host's qemu-aarch64-static, which
  # trixie-run.sh binds in): trixie's aarch64 GCC 14 and the arm64 multiarch libraries. yaml-cpp: the
  # headers of the native -dev package with the arm64 runtime library (toolchain/cmake/FacecapDeps.cmake).
  g++-aarch64-linux-gnu
  libopencv-core-dev:arm64 libopencv-imgproc-dev:arm64 libgtest-dev:arm64 libgmock-dev:arm64
  libmodbus-dev:arm64 libgpiod-dev:arm64 libcamera0.4:arm64 libturbojpeg0-dev:arm64
  libsystemd-dev:arm64 zlib1g-dev:arm64 libyaml-cpp0.8:arm64
)
# libcamera-dev trees unpacked beside the installed one (toolchain/trixie-unpack-libcamera.sh): ARCH SUITE DEST.
TRIXIE_LIBCAMERA_UNPACK=(
  "arm64 trixie /opt/libcamera-arm64"
  "amd64 trixie-backports /opt/libcamera-backports"
)

ROOT="${FACECAP_TRIXIE_ROOT:-/var/cache/facecap/trixie}"
MIRROR="${FACECAP_TRIXIE_MIRROR:-http://deb.debian.org/debian}"
STAMP="$ROOT/.facecap-packages"
log() { echo "[trixie-chroot] $*" >&2; }

SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
if ! command -v debootstrap > /dev/null; then
  log "installing debootstrap"
  $SUDO apt-get install -y -q --no-install-recommends debootstrap
fi

want="$(printf '%s\n' "${TRIXIE_PACKAGES[@]}" | sort -u)"
want_hash="$( (printf '%s' "$want"; printf '%s\n' "${TRIXIE_LIBCAMERA_UNPACK[@]}"; cat "$(dirname "$0")/trixie-unpack-libcamera.sh") |
  sha256sum | cut -d' ' -f1)"

$SUDO mkdir -p "$(dirname "$ROOT")"
exec 9> "$ROOT.lock"
flock 9

# Runs CMD in the chroot with /proc, /sys and /dev mounted for apt (only while this script holds the lock).
in_chroot() {
  local m mounted=()
  for m in proc sys dev dev/pts; do
    if ! mountpoint -q "$ROOT/$m"; then
      case $m in
        proc) $SUDO mount -t proc proc "$ROOT/proc" ;;
        sys) $SUDO mount -t sysfs sysfs "$ROOT/sys" ;;
        dev) $SUDO mount --bind /dev "$ROOT/dev" ;;
        dev/pts) $SUDO mount -t devpts devpts "$ROOT/dev/pts" ;;
      esac
      mounted=("$m" "${mounted[@]}")
    fi
  done
  local rc=0
  $SUDO env -i PATH=/usr/sbin:/usr/bin:/sbin:/bin DEBIAN_FRONTEND=noninteractive LANG=C.UTF-8 \
    chroot "$ROOT" "$@" || rc=$?
  for m in "${mounted[@]}"; do $SUDO umount -l "$ROOT/$m" || true; done
  return $rc
}

if [ -f "$STAMP" ] && [ "$(cat "$STAMP")" = "$want_hash" ] && [ -x "$ROOT/usr/bin/cmake" ]; then
  echo "$ROOT"
  exit 0
fi

t0=$SECONDS
if [ ! -x "$ROOT/usr/bin/apt-get" ] || [ ! -f "$ROOT/.facecap-bootstrapped" ]; then
  log "debootstrap --variant=minbase trixie into $ROOT (from $MIRROR)"
  # Refuse to delete anything still mounted inside an old, broken chroot.
  if grep -q " $ROOT/" /proc/mounts; then
    log "error: $ROOT has mounts inside it; unmount them first"; exit 1
  fi
  $SUDO rm -rf "$ROOT"
  $SUDO debootstrap --variant=minbase --arch=amd64 \
    --keyring=/usr/share/keyrings/debian-archive-keyring.gpg trixie "$ROOT" "$MIRROR" >&2
  # No service may start inside the chroot while packages install.
  printf '#!/bin/sh\nexit 101\n' | $SUDO tee "$ROOT/usr/sbin/policy-rc.d" > /dev/null
  $SUDO chmod 755 "$ROOT/usr/sbin/policy-rc.d"
  printf 'APT::Install-Recommends "false";\nAPT::Install-Suggests "false";\n' |
    $SUDO tee "$ROOT/etc/apt/apt.conf.d/90facecap" > /dev/null
  $SUDO touch "$ROOT/.facecap-bootstrapped"
  log "debootstrap done in $((SECONDS - t0)) s"
fi

$SUDO cp /etc/resolv.conf "$ROOT/etc/resolv.conf" 2> /dev/null || true
log "installing ${#TRIXIE_PACKAGES[@]} packages"
if printf '%s\n' "${TRIXIE_PACKAGES[@]}" | grep -q ':arm64$' &&
  ! in_chroot dpkg --print-foreign-architectures | grep -qx arm64; then
  in_chroot dpkg --add-architecture arm64
fi
in_chroot apt-get update -q >&2
in_chroot apt-get install -y -q "${TRIXIE_PACKAGES[@]}" >&2
in_chroot apt-get clean >&2
$SUDO cp "$(dirname "$0")/trixie-unpack-libcamera.sh" "$ROOT/usr/local/bin/facecap-unpack-libcamera"
for u in "${TRIXIE_LIBCAMERA_UNPACK[@]}"; do
  # shellcheck disable=SC2086 # "ARCH SUITE DEST"
  in_chroot /usr/local/bin/facecap-unpack-libcamera $u >&2
done
echo "$want_hash" | $SUDO tee "$STAMP" > /dev/null
log "chroot ready in $((SECONDS - t0)) s"
echo "$ROOT"
