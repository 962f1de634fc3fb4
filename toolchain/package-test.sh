#!/usr/bin/env bash
# The facecap packages on Debian 13 trixie (docs/daemon.md, "Packaging"), from a trixie build tree that holds
# facecapd and facecap (the trixie stage's build/trixie-release):
#   1. cpack in the chroot -> facecap_*_amd64.deb, facecap-host_*_amd64.deb (Depends from trixie's dpkg-shlibdeps)
#   2. systemd-analyze security --offline=true of the packaged unit: exposure <= 4.0
#   3. in a throwaway overlay over the cached chroot (never the chroot itself): apt-get install --simulate, then
#      apt-get install ./facecap_*.deb with a Raspberry Pi 4 device-tree model; the user, its groups, the gpio
#      group, the board link, the state folders' owner; udevadm verify of the installed rule; with MODEL copied to
#      /var/lib/facecap/models/default.fcm, as the service user: `facecapd --check-config --offline` passes and
#      plain `--check-config` names the missing camera and GPIO chip and fails; dpkg --purge keeps the models;
#      upgrades from 0.1.0 (board.yaml a conffile): unedited it becomes the link, edited it stays.
# usage: toolchain/package-test.sh BUILD_DIR [MODEL.fcm]      (root or sudo; 16 s with a model)
# Without MODEL the tree's `facecap` trains one in the chroot from $FACECAP_DATA/talking_face (every 20th of the
# first 500 frames, the daemon tests' recipe; a few seconds in a Release tree).
set -euo pipefail
SRC="$(cd "$(dirname "$0")/.." && pwd)"
log() { echo "[package-test] $*"; }
fail() { echo -e "[package-test] FAIL: $*" >&2; exit 1; }

# ---- 3, in a private mount namespace (re-run of this script by the part below) ----
if [ "${FACECAP_PACKAGE_TEST_INNER:-}" = 1 ]; then
  tmp="$(mktemp -d /tmp/facecap-package-test-XXXXXX)"
  m="$tmp/merged"
  cleanup() { umount -R -l "$m" 2> /dev/null || true; rm -rf "$tmp"; }
  trap cleanup EXIT
  mkdir -p "$tmp/upper" "$tmp/work" "$m"
  mount -t overlay overlay -o "lowerdir=$FACECAP_PACKAGE_ROOT,upperdir=$tmp/upper,workdir=$tmp/work" "$m"
  mount -t proc proc "$m/proc"
  mount -t sysfs sysfs "$m/sys"
  mount --rbind /dev "$m/dev"
  mkdir -p "$m/tmp/pkg"
  cp $FACECAP_PACKAGE_DEBS "$m/tmp/pkg/"
  cp "$FACECAP_PACKAGE_MODEL" "$m/tmp/pkg/model.fcm"
  cp "$SRC/toolchain/package-test-inner.sh" "$m/tmp/pkg/"
  chroot "$m" /usr/bin/env -i PATH=/usr/sbin:/usr/bin:/sbin:/bin LANG=C.UTF-8 DEBIAN_FRONTEND=noninteractive \
    /bin/sh /tmp/pkg/package-test-inner.sh
  exit 0
fi

if [ $# -lt 1 ] || [ $# -gt 2 ]; then
  echo "usage: $0 BUILD_DIR [MODEL.fcm]" >&2
  exit 2
fi
BUILD="$(cd "$1" && pwd)"
[ -f "$BUILD/CPackConfig.cmake" ] || fail "$BUILD is not a configured build tree"
case "$BUILD" in "$SRC"/*) ;; *) fail "$BUILD must be inside $SRC (the chroot sees only the tree)" ;; esac
ROOT="$("$SRC/toolchain/trixie-chroot.sh")"
t0=$SECONDS
if [ $# -eq 2 ]; then
  MODEL="$(cd "$(dirname "$2")" && pwd)/$(basename "$2")"
  [ -f "$MODEL" ] || fail "no model $MODEL"
else
  data="${FACECAP_DATA:-$(cd "$SRC/.." && pwd)/shared/data}/talking_face"
  [ -f "$data/images/franck_00000.jpg" ] || fail "no MODEL given and no Talking Face data in $data to train one"
  MODEL="$BUILD/packages-test-model/model.fcm"
  rm -rf "$BUILD/packages-test-model"
  "$SRC/toolchain/trixie-run.sh" sh -c '"$0/bin/facecap" adapt --sequence "$1" --frames 0:500:20 --out "$0/packages-test-model/fit" \
      --no-overlays && "$0/bin/facecap" train --sequence "$1" --fits "$0/packages-test-model/fit" --frames 0:500:20 --out "$2"' \
    "$BUILD" "$data" "$MODEL" > "$BUILD/packages-test-model.log" 2>&1 ||
    { cat "$BUILD/packages-test-model.log" >&2; fail "training the test model failed"; }
  log "model trained in $((SECONDS - t0)) s: $MODEL"
fi

# ---- 1. the packages, built by trixie's cpack and dpkg-shlibdeps ----
OUT="$BUILD/packages-test"
rm -rf "$OUT"
"$SRC/toolchain/trixie-run.sh" cpack --config "$BUILD/CPackConfig.cmake" -G DEB -B "$OUT" > "$BUILD/packages-test.log" 2>&1 ||
  { cat "$BUILD/packages-test.log" >&2; fail "cpack in the trixie chroot failed"; }
unit="$(ls "$OUT"/facecap_*_amd64.deb | head -n1)"
host="$(ls "$OUT"/facecap-host_*_amd64.deb | head -n1)"
log "$(basename "$unit") Depends: $(dpkg-deb -f "$unit" Depends)"
log "$(basename "$host") Depends: $(dpkg-deb -f "$host" Depends)"
dpkg-deb -f "$unit" Version | grep -q '~deb13$' || fail "the trixie package's version does not end in ~deb13"
dpkg-deb -f "$unit" Depends | grep -q 'libcamera-ipa' || fail "facecap does not depend on libcamera-ipa"

# ---- 2. the hardening figure of the packaged unit ----
mkdir -p "$OUT/x"
dpkg-deb -x "$unit" "$OUT/x"
security="$("$SRC/toolchain/trixie-run.sh" systemd-analyze security --offline=true --no-pager \
  "$OUT/x/lib/systemd/system/facecapd.service" 2>&1)" || true
figure="$(echo "$security" | sed -n 's/.*Overall exposure level for facecapd.service: \([0-9.]*\).*/\1/p')"
[ -n "$figure" ] || fail "systemd-analyze security gave no figure:\n$security"
log "systemd-analyze security --offline=true facecapd.service: $figure"
awk -v f="$figure" 'BEGIN { exit !(f <= 4.0) }' || fail "exposure $figure is above 4.0:\n$security"

# ---- 3. install into a throwaway overlay over the cached chroot ----
SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
$SUDO env FACECAP_PACKAGE_TEST_INNER=1 FACECAP_PACKAGE_ROOT="$ROOT" FACECAP_PACKAGE_DEBS="$unit $host" \
  FACECAP_PACKAGE_MODEL="$MODEL" unshare --mount --propagation private -- "$0"
rm -rf "$OUT/x"
log "all checks passed in $((SECONDS - t0)) s"
