#!/usr/bin/env bash
# Builds the two Debian packages with cpack from an already built tree and checks them (docs/daemon.md,
# "Packaging"): facecap (the unit) and facecap-host (the `facecap` CLI): control fields (Depends from
# dpkg-shlibdeps, libcamera-ipa), contents, conffiles and maintainer scripts, the binaries' machine code and
# NEEDED entries (the unit never links a host-only library), the unit file's user and hardening, and
# facecap-select-board's choice of board for each Pi model.
# usage: test_facecapd_package.sh BINARY_DIR DEB_ARCH CPACK SOURCE_DIR HAVE_STUDIO(ON|OFF)
set -euo pipefail
bin_dir="$1" arch="$2" cpack="$3" src="$4" have_studio="${5:-OFF}"
out="$(mktemp -d "${TMPDIR:-/tmp}/facecap_package_XXXXXX")"
trap 'rm -rf "$out"' EXIT

fail() { echo -e "FAIL: $*" >&2; exit 1; }

"$cpack" --config "$bin_dir/CPackConfig.cmake" -G DEB -B "$out" > "$out/cpack.log" 2>&1 || {
    cat "$out/cpack.log" >&2
    fail "cpack -G DEB failed"
}
unit="$(ls "$out"/facecap_*_"$arch".deb 2> /dev/null | head -n1)"
host="$(ls "$out"/facecap-host_*_"$arch".deb 2> /dev/null | head -n1)"
[ -n "$unit" ] && [ -n "$host" ] || fail "cpack did not write facecap_*_$arch.deb and facecap-host_*_$arch.deb: $(ls "$out")"
echo "packages: $(basename "$unit") $(basename "$host")"

# Host-only libraries (sonames and Debian package names): the studio's HTTP server, video, PNG, calibration and
# landmarker libraries of the host tools.
host_only_so='^(libcpp-httplib|libavformat|libavcodec|libavutil|libswscale|libspng|libpng|libdlib|libopencv_calib3d|libopencv_imgcodecs|libopencv_videoio|libopencv_highgui|libssl|libcrypto|libbrotli)'
host_only_pkg='^(libcpp-httplib|libavformat|libavcodec|libavutil|libswscale|libspng|libpng|libdlib|libopencv-calib3d|libopencv-imgcodecs|libopencv-videoio|libopencv-highgui|libssl|libbrotli)'
depends_of() { dpkg-deb -f "$1" Depends | tr ',' '\n' | sed 's/^ *//; s/ .*//; s/:any$//'; }

# ---- control fields ----
for deb in "$unit" "$host"; do
    [ "$(dpkg-deb -f "$deb" Architecture)" = "$arch" ] || fail "$(basename "$deb"): Architecture is not $arch"
    dpkg-deb -f "$deb" Version | grep -Eq '^[0-9.]+-[0-9]+~deb[0-9]+$' ||
        fail "$(basename "$deb"): Version $(dpkg-deb -f "$deb" Version) is not UPSTREAM-REVISION~debN"
done
[ "$(dpkg-deb -f "$unit" Package)" = facecap ] || fail "the unit package is not named facecap"
[ "$(dpkg-deb -f "$host" Package)" = facecap-host ] || fail "the host package is not named facecap-host"
unit_deps="$(depends_of "$unit")"
host_deps="$(depends_of "$host")"
# dpkg-shlibdeps: one package per linked library, each the one that holds its soname on this system.
for want in libcamera-ipa systemd libsystemd0 libmodbus5 libc6; do
    echo "$unit_deps" | grep -qx "$want" || fail "facecap's Depends lacks $want:\n$(dpkg-deb -f "$unit" Depends)"
done
echo "$unit_deps" | grep -Eq '^libcamera0\.[0-9.]+$' || fail "facecap's Depends names no libcamera runtime package"
echo "$unit_deps" | grep -Eq '^libgpiod' || fail "facecap's Depends names no libgpiod package"
if echo "$unit_deps" | grep -Eq "$host_only_pkg"; then fail "facecap depends on a host-only package:\n$unit_deps"; fi
echo "$host_deps" | grep -qx libc6 || fail "facecap-host's Depends lacks libc6"
if [ "$have_studio" = ON ]; then
    echo "$host_deps" | grep -Eq '^libcpp-httplib' || fail "the studio is built but facecap-host does not depend on cpp-httplib"
fi

# ---- contents ----
list() { dpkg-deb -c "$1" | awk '{print $6}'; }
unit_files="$(list "$unit")"
host_files="$(list "$host")"
for path in ./usr/bin/facecapd ./usr/sbin/facecap-select-board ./lib/systemd/system/facecapd.service \
            ./usr/lib/udev/rules.d/60-facecap.rules ./usr/lib/sysusers.d/facecap.conf ./etc/default/facecapd \
            ./usr/share/facecap/boards/rpi4.yaml ./usr/share/facecap/boards/rpi5.yaml ./usr/share/facecap/boards/cm4.yaml \
            ./usr/share/facecap/boards/host-sim.yaml ./var/lib/facecap/models/ ./var/lib/facecap/sessions/ \
            ./usr/share/doc/facecap/copyright ./usr/share/doc/facecap/changelog.gz \
            ./usr/share/bash-completion/completions/facecapd; do
    echo "$unit_files" | grep -qx -- "$path" || fail "dpkg-deb -c facecap does not list $path"
done
for path in ./usr/bin/facecap ./usr/share/doc/facecap-host/copyright ./usr/share/doc/facecap-host/changelog.gz \
            ./usr/share/bash-completion/completions/facecap; do
    echo "$host_files" | grep -qx -- "$path" || fail "dpkg-deb -c facecap-host does not list $path"
done
for prog in facecap facecapd; do
    [ ! -s "$bin_dir/man/$prog.1" ] || echo "$unit_files$host_files" | grep -qx -- "./usr/share/man/man1/$prog.1" ||
        fail "neither package lists ./usr/share/man/man1/$prog.1"
done
if echo "$unit_files" | grep -qx ./usr/bin/facecap; then fail "the unit package carries the host CLI /usr/bin/facecap"; fi
if echo "$unit_files" | grep -qx ./etc/facecap/board.yaml; then
    fail "/etc/facecap/board.yaml is in the package (postinst links it to this Pi's board)"
fi
if echo "$unit_files$host_files" | grep -q '\.fcm$'; then fail "a model bundle (.fcm) is in a package"; fi

# ---- control files ----
dpkg-deb -e "$unit" "$out/control"
[ "$(cat "$out/control/conffiles")" = /etc/default/facecapd ] ||
    fail "conffiles is not exactly /etc/default/facecapd: $(cat "$out/control/conffiles")"
for s in postinst prerm postrm; do [ -x "$out/control/$s" ] || fail "no executable $s"; done
grep -q 'systemctl stop facecapd.service' "$out/control/prerm" || fail "prerm does not stop facecapd.service"
grep -q 'systemd-sysusers facecap.conf' "$out/control/postinst" || fail "postinst does not make the service user"
grep -q 'facecap-select-board --if-unset' "$out/control/postinst" || fail "postinst does not choose the board"

# ---- payload ----
dpkg-deb -x "$unit" "$out/root"
dpkg-deb -x "$host" "$out/root"
for d in facecap facecap-host; do
    zcat "$out/root/usr/share/doc/$d/changelog.gz" | head -n1 | grep -q "^facecap (" || fail "$d's changelog.gz is not a Debian changelog"
    grep -q '^Format: https://www.debian.org/doc/packaging-manuals/copyright-format/1.0/' "$out/root/usr/share/doc/$d/copyright" ||
        fail "$d's copyright is not in the copyright format"
done
service="$out/root/lib/systemd/system/facecapd.service"
for line in Type=notify User=facecap NoNewPrivileges=yes ProtectSystem=strict PrivateTmp=yes ProtectHome=yes \
            DevicePolicy=closed "ReadWritePaths=/var/lib/facecap/sessions /var/lib/facecap/models" \
            "DeviceAllow=char-video4linux rw" "DeviceAllow=char-media rw" "DeviceAllow=char-dma_heap rw" \
            "DeviceAllow=char-gpiochip rw" "DeviceAllow=char-ttyAMA rw"; do
    grep -qx -- "$line" "$service" || fail "the unit has no line '$line'"
done
grep -Eq '^SupplementaryGroups=.*\bvideo\b.*\bgpio\b' "$service" || fail "the unit's user is not in video and gpio"
grep -Eq '^RestrictAddressFamilies=.*\bAF_NETLINK\b' "$service" || fail "the unit does not allow AF_NETLINK"
grep -q "^ExecStart=/usr/bin/facecapd --board /etc/facecap/board.yaml" "$service" ||
    fail "the unit does not start /usr/bin/facecapd with /etc/facecap/board.yaml"
grep -qx 'SUBSYSTEM=="gpio", KERNEL=="gpiochip\[0-9\]\*", GROUP="gpio", MODE="0660"' \
    "$out/root/usr/lib/udev/rules.d/60-facecap.rules" || fail "the udev rule does not give the gpio group /dev/gpiochip*"

case "$arch" in
    arm64) want="ARM aarch64" ;;
    amd64) want="x86-64" ;;
    *) want="" ;;
esac
unit_programs=(facecapd)
# The arm64 `facecap` is the unit's too (issue 17): it never links a host-only library either.
if [ "$arch" = arm64 ]; then unit_programs+=(facecap); fi
for b in facecapd facecap; do
    f="$out/root/usr/bin/$b"
    [ -z "$want" ] || file -b "$f" | grep -q "$want" || fail "/usr/bin/$b is not $want code: $(file -b "$f")"
done
for b in "${unit_programs[@]}"; do
    needed="$(readelf -d "$out/root/usr/bin/$b" | sed -n 's/.*(NEEDED).*\[\(.*\)\]/\1/p')"
    [ -n "$needed" ] || fail "readelf found no NEEDED entry in /usr/bin/$b"
    if echo "$needed" | grep -Eq "$host_only_so"; then
        fail "/usr/bin/$b ($arch) links a host-only library: $(echo "$needed" | grep -E "$host_only_so" | tr '\n' ' ')"
    fi
done

# ---- facecap-select-board: the board for each Pi model, the user's own file kept ----
sel="$out/root/usr/sbin/facecap-select-board"
export FACECAP_BOARDS_DIR="$out/root/usr/share/facecap/boards" FACECAP_ETC_DIR="$out/etc" FACECAP_DT_MODEL="$out/model"
link="$out/etc/board.yaml"
pick() { # pick MODEL -> the board file name the link points at
    rm -rf "$out/etc"
    printf '%s\0' "$1" > "$FACECAP_DT_MODEL"
    "$sel" --if-unset > /dev/null 2>&1
    if [ -L "$link" ]; then basename "$(readlink "$link")"; else echo none; fi
}
for case in "Raspberry Pi 4 Model B Rev 1.4=rpi4.yaml" "Raspberry Pi 400 Rev 1.0=rpi4.yaml" \
            "Raspberry Pi 5 Model B Rev 1.0=rpi5.yaml" "Raspberry Pi Compute Module 4 Rev 1.0=cm4.yaml" \
            "Raspberry Pi Compute Module 5 Rev 1.0=rpi5.yaml" "Raspberry Pi 3 Model B Rev 1.2=none"; do
    got="$(pick "${case%=*}")"
    [ "$got" = "${case#*=}" ] || fail "facecap-select-board: model '${case%=*}' gave $got, expected ${case#*=}"
done
printf 'Raspberry Pi 3 Model B Rev 1.2\0' > "$FACECAP_DT_MODEL"
if msg="$("$sel" 2>&1)"; then fail "facecap-select-board succeeded for a Pi 3"; fi
echo "$msg" | grep -q "rpi4" || fail "facecap-select-board does not list the boards to choose from: $msg"
# An upgrade keeps the link made before, whatever the model says now; an explicit board replaces it.
pick "Raspberry Pi 5 Model B Rev 1.0" > /dev/null
printf 'Raspberry Pi 4 Model B Rev 1.4\0' > "$FACECAP_DT_MODEL"
"$sel" --if-unset > /dev/null
[ "$(basename "$(readlink "$link")")" = rpi5.yaml ] || fail "--if-unset replaced the board chosen before"
"$sel" cm4 > /dev/null
[ "$(basename "$(readlink "$link")")" = cm4.yaml ] || fail "facecap-select-board cm4 did not link cm4.yaml"
if "$sel" rpi9 > /dev/null 2>&1; then fail "facecap-select-board accepted an unknown board"; fi
[ "$(basename "$(readlink "$link")")" = cm4.yaml ] || fail "an unknown board changed the link"
# The user's own file is never replaced.
rm "$link" && echo "# mine" > "$link"
"$sel" --if-unset > /dev/null
if "$sel" rpi4 > /dev/null 2>&1; then fail "facecap-select-board rpi4 replaced the user's own board file"; fi
[ "$(cat "$link")" = "# mine" ] || fail "the user's own board file changed"

echo "ok: $(basename "$unit") ($(echo "$unit_files" | wc -l) entries), $(basename "$host") ($(echo "$host_files" | wc -l) entries)"
echo "facecap Depends: $(dpkg-deb -f "$unit" Depends)"
echo "facecap-host Depends: $(dpkg-deb -f "$host" Depends)"
