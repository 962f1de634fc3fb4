#!/usr/bin/env bash
# Builds the facecap .deb with cpack from an already built tree and checks its architecture and contents.
# usage: test_facecapd_package.sh BINARY_DIR DEB_ARCH CPACK SOURCE_DIR
set -euo pipefail
bin_dir="$1" arch="$2" cpack="$3" src="$4"
out="$(mktemp -d "${TMPDIR:-/tmp}/facecap_package_XXXXXX")"
trap 'rm -rf "$out"' EXIT

fail() { echo "FAIL: $*" >&2; exit 1; }

"$cpack" --config "$bin_dir/CPackConfig.cmake" -G DEB -B "$out" > "$out/cpack.log" 2>&1 || {
    cat "$out/cpack.log" >&2
    fail "cpack -G DEB failed"
}
deb="$(ls "$out"/*.deb 2>/dev/null | head -n1)"
[ -n "$deb" ] || fail "cpack wrote no .deb into $out"
echo "package: $(basename "$deb")"

info="$(dpkg-deb -I "$deb")"
echo "$info" | grep -q "^ Architecture: $arch\$" || fail "expected 'Architecture: $arch' in dpkg-deb -I:\n$info"
echo "$info" | grep -q "^ Package: facecap\$" || fail "package name is not facecap"
echo "$info" | grep -q "^ Depends: .*libsystemd0" || fail "Depends does not list libsystemd0"

contents="$(dpkg-deb -c "$deb")"
for path in ./usr/bin/facecapd ./usr/bin/facecap ./etc/facecap/board.yaml ./lib/systemd/system/facecapd.service \
            ./usr/share/facecap/boards/rpi4.yaml ./usr/share/facecap/boards/rpi5.yaml ./usr/share/facecap/boards/cm4.yaml \
            ./usr/share/facecap/boards/host-sim.yaml ./var/lib/facecap/models/ ./var/lib/facecap/sessions/; do
    echo "$contents" | awk '{print $6}' | grep -qx -- "$path" || fail "dpkg-deb -c does not list $path"
done
# Man pages (when the build made them: help2man) and the bash completion of both programs.
for prog in facecap facecapd; do
    [ ! -s "$bin_dir/man/$prog.1" ] || echo "$contents" | awk '{print $6}' | grep -qx -- "./usr/share/man/man1/$prog.1" ||
        fail "dpkg-deb -c does not list ./usr/share/man/man1/$prog.1"
    echo "$contents" | awk '{print $6}' | grep -qx -- "./usr/share/bash-completion/completions/$prog" ||
        fail "dpkg-deb -c does not list the bash completion of $prog"
done
if echo "$contents" | grep -q '\.fcm$'; then fail "a model bundle (.fcm) is in the package"; fi

# Control files: conffile, maintainer scripts.
dpkg-deb -e "$deb" "$out/control"
grep -qx /etc/facecap/board.yaml "$out/control/conffiles" || fail "/etc/facecap/board.yaml is not a conffile"
[ -x "$out/control/postinst" ] || fail "no executable postinst"

# Payload: the default config is the Pi 4 board file, the unit is Type=notify, the binaries are $arch code.
dpkg-deb -x "$deb" "$out/root"
cmp -s "$out/root/etc/facecap/board.yaml" "$src/board/boards/rpi4.yaml" || fail "/etc/facecap/board.yaml is not rpi4.yaml"
grep -qx "Type=notify" "$out/root/lib/systemd/system/facecapd.service" || fail "the unit is not Type=notify"
grep -q "^ExecStart=/usr/bin/facecapd --board /etc/facecap/board.yaml" "$out/root/lib/systemd/system/facecapd.service" ||
    fail "the unit does not start /usr/bin/facecapd with /etc/facecap/board.yaml"
case "$arch" in
    arm64) want="ARM aarch64" ;;
    amd64) want="x86-64" ;;
    *) want="" ;;
esac
if [ -n "$want" ]; then
    for b in facecapd facecap; do
        file -b "$out/root/usr/bin/$b" | grep -q "$want" || fail "/usr/bin/$b is not $want code: $(file -b "$out/root/usr/bin/$b")"
    done
fi
echo "ok: $(basename "$deb"): Architecture $arch, $(echo "$contents" | wc -l) entries"
