#!/usr/bin/env bash
# Run inside the trixie chroot (by toolchain/trixie-chroot.sh, once): unpacks libcamera-dev of ARCH from SUITE,
# with its runtime package, into DEST without installing them, and points their .pc files into DEST.
#   - arm64 from trixie: libcamera-dev is not co-installable for two architectures (it conflicts with its
#     amd64 self), so the arm64 cross build takes it from here; libcamera0.4:arm64 itself is installed
#     (its dependencies) by the package list.
#   - amd64 from trixie-backports (e.g. 0.7.1): a newer libcamera beside the system's 0.4, which every other
#     build keeps using.
#   toolchain/trixie-unpack-libcamera.sh ARCH SUITE DEST
set -euo pipefail
ARCH="$1" SUITE="$2" DEST="$3"
case "$ARCH" in
  amd64) TRIPLET=x86_64-linux-gnu ;;
  arm64) TRIPLET=aarch64-linux-gnu ;;
  *) echo "$0: unknown architecture $ARCH" >&2; exit 2 ;;
esac
MIRROR="${FACECAP_TRIXIE_MIRROR:-http://deb.debian.org/debian}"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
mkdir -p "$tmp/lists/partial" "$tmp/debs"
echo "deb [arch=$ARCH] $MIRROR $SUITE main" > "$tmp/sources.list"
# A private sources list and package lists: the chroot's own apt configuration is left as it is.
O=(-o "Dir::Etc::SourceList=$tmp/sources.list" -o Dir::Etc::SourceParts=/nonexistent
  -o "Dir::State::Lists=$tmp/lists")
apt-get "${O[@]}" update -q > "$tmp/update.log" 2>&1 || { cat "$tmp/update.log" >&2; exit 1; }
info="$(apt-cache "${O[@]}" show "libcamera-dev:$ARCH")"
version="$(sed -n 's/^Version: //p' <<< "$info" | head -n1)"
runtime="$(sed -n 's/^Depends: .*\(libcamera[0-9][0-9.]*\) (= .*/\1/p' <<< "$info" | head -n1)"
[ -n "$version" ] && [ -n "$runtime" ] || { echo "$0: no libcamera-dev:$ARCH in $SUITE" >&2; exit 1; }
(cd "$tmp/debs" && apt-get "${O[@]}" download "libcamera-dev:$ARCH=$version" "$runtime:$ARCH=$version" > /dev/null)
rm -rf "$DEST"
for d in "$tmp"/debs/*.deb; do dpkg-deb -x "$d" "$DEST"; done
sed -i "s|^prefix=/usr\$|prefix=$DEST/usr|" "$DEST/usr/lib/$TRIPLET/pkgconfig"/*.pc
echo "$version" > "$DEST/.facecap-version"
echo "[trixie-chroot] libcamera $version ($runtime:$ARCH, $SUITE) unpacked into $DEST" >&2
