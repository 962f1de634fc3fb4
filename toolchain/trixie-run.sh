#!/usr/bin/env bash
# toolchain/trixie-run.sh CMD...: runs CMD as root inside the Debian 13 trixie chroot (toolchain/trixie-chroot.sh
# makes it on first use), in the source tree, which is bind-mounted at the same path as outside. FACECAP_DATA
# (default ../shared/data beside the tree) is bind-mounted read-only at its own path and FACECAP_REQUIRE_DATA=1
# is set when it exists. /proc, /sys, /dev (with /dev/pts and /dev/shm) are mounted for CMD.
# Every mount lives in a private mount namespace of this run (unshare -m), so nothing leaks into the host or
# into another run going on at the same time, and all of it is gone when CMD exits (the trap unmounts too).
# ccache inside the chroot: /var/cache/ccache of the chroot (kept with it).
set -euo pipefail

SRC="$(cd "$(dirname "$0")/.." && pwd)"
if [ $# -eq 0 ]; then
  echo "usage: $0 CMD [ARGS...]" >&2
  exit 2
fi
ROOT="$("$SRC/toolchain/trixie-chroot.sh")"
export FACECAP_DATA="${FACECAP_DATA:-$(cd "$SRC/.." && pwd)/shared/data}"

# The part below runs in the new mount namespace.
if [ "${FACECAP_TRIXIE_INNER:-}" != 1 ]; then
  SUDO=""
  if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
  exec $SUDO env FACECAP_TRIXIE_INNER=1 FACECAP_DATA="$FACECAP_DATA" \
    unshare --mount --propagation private -- "$0" "$@"
fi

mounts=()
cleanup() {
  local i
  for ((i = ${#mounts[@]} - 1; i >= 0; i--)); do umount -l "${mounts[$i]}" 2> /dev/null || true; done
}
trap cleanup EXIT
bind() { # bind SRC DST [ro]
  mkdir -p "$2"
  mount --rbind "$1" "$2"
  mounts+=("$2")
  if [ "${3:-}" = ro ]; then mount -o remount,bind,ro "$2"; fi
}

mount -t proc proc "$ROOT/proc" && mounts+=("$ROOT/proc")
mount -t sysfs sysfs "$ROOT/sys" && mounts+=("$ROOT/sys")
bind /dev "$ROOT/dev"
bind "$SRC" "$ROOT$SRC"
# The host's qemu-aarch64-static runs the arm64 cross build's tests (as in the Debian 12 aarch64 stage).
if [ -x /usr/bin/qemu-aarch64-static ]; then
  touch "$ROOT/usr/local/bin/qemu-aarch64-static"
  mount --bind /usr/bin/qemu-aarch64-static "$ROOT/usr/local/bin/qemu-aarch64-static"
  mounts+=("$ROOT/usr/local/bin/qemu-aarch64-static")
fi
require_data=""
if [ -d "$FACECAP_DATA" ]; then
  bind "$FACECAP_DATA" "$ROOT$FACECAP_DATA" ro
  require_data=1
fi

envs=(PATH=/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin HOME=/root LANG=C.UTF-8 TERM="${TERM:-dumb}"
  FACECAP_DATA="$FACECAP_DATA" CCACHE_DIR=/var/cache/ccache CCACHE_BASEDIR="$(dirname "$SRC")"
  CMAKE_C_COMPILER_LAUNCHER=ccache CMAKE_CXX_COMPILER_LAUNCHER=ccache
  CTEST_PARALLEL_LEVEL="${CTEST_PARALLEL_LEVEL:-2}" CMAKE_BUILD_PARALLEL_LEVEL="${CMAKE_BUILD_PARALLEL_LEVEL:-2}")
if [ -n "$require_data" ]; then envs+=(FACECAP_REQUIRE_DATA=1); fi
if [ -n "${CI:-}" ]; then envs+=(CI="$CI"); fi
# CCACHE_DISABLE=1 measures a build as on a fresh machine, whose chroot has an empty ccache.
if [ -n "${CCACHE_DISABLE:-}" ]; then envs+=(CCACHE_DISABLE="$CCACHE_DISABLE"); fi
for v in $(compgen -e | grep '^FACECAP_' | grep -v -e '^FACECAP_DATA$' -e '^FACECAP_TRIXIE_INNER$' -e '^FACECAP_REQUIRE_DATA$'); do
  envs+=("$v=${!v}")
done

rc=0
chroot "$ROOT" /usr/bin/env -i "${envs[@]}" /bin/sh -c 'cd "$0" && exec "$@"' "$SRC" "$@" || rc=$?
exit $rc
