#!/bin/sh
# Run by toolchain/package-test.sh inside a throwaway overlay of the trixie chroot (never on a real system):
# installs /tmp/pkg/facecap_*.deb and facecap-host_*.deb and checks what the install made.
set -eu
cd /tmp/pkg
say() { echo "[package-test] $*"; }
fail() { echo "[package-test] FAIL: $*" >&2; exit 1; }

# The dependencies resolve from the archive's package lists (nothing is installed by --simulate).
apt-get install --simulate ./facecap_*.deb ./facecap-host_*.deb > simulate.txt 2>&1 ||
    { cat simulate.txt >&2; fail "apt-get install --simulate failed"; }
grep -q '^Inst facecap ' simulate.txt || { cat simulate.txt >&2; fail "apt-get --simulate would not install facecap"; }
say "apt-get install --simulate: $(grep -c '^Inst ' simulate.txt) to install ($(grep '^Inst ' simulate.txt | cut -d' ' -f2 | tr '\n' ' '))"

# The install, on a "Raspberry Pi 4" (postinst reads the model from FACECAP_DT_MODEL instead of /proc/device-tree).
printf 'Raspberry Pi 4 Model B Rev 1.5\000' > dt-model
FACECAP_DT_MODEL=/tmp/pkg/dt-model apt-get install -y -q ./facecap_*.deb ./facecap-host_*.deb > install.txt 2>&1 ||
    { cat install.txt >&2; fail "apt-get install ./facecap_*.deb failed"; }
grep -q "facecap-select-board: .*board rpi4" install.txt || { cat install.txt >&2; fail "postinst did not pick rpi4"; }

getent group gpio > /dev/null || fail "postinst made no gpio group"
groups="$(id -nG facecap)" || fail "postinst made no user facecap"
for g in facecap video gpio dialout; do
    echo " $groups " | grep -q " $g " || fail "user facecap is not in group $g ($groups)"
done
[ "$(getent passwd facecap | cut -d: -f7)" = /usr/sbin/nologin ] || fail "facecap has a login shell"
say "user facecap: groups $groups"
[ "$(readlink /etc/facecap/board.yaml)" = /usr/share/facecap/boards/rpi4.yaml ] ||
    fail "/etc/facecap/board.yaml does not link rpi4.yaml: $(ls -l /etc/facecap)"
for d in models sessions; do
    [ "$(stat -c %U:%G /var/lib/facecap/$d)" = facecap:facecap ] || fail "/var/lib/facecap/$d is not facecap's"
done
udevadm verify /usr/lib/udev/rules.d/60-facecap.rules > verify.txt 2>&1 ||
    { cat verify.txt >&2; fail "udevadm verify of the installed rule failed"; }
say "udevadm verify 60-facecap.rules: $(tr '\n' ' ' < verify.txt)"

# The configuration check as the service user, with a model copied in.
install -m 644 model.fcm /var/lib/facecap/models/default.fcm
as_facecap() { setpriv --reuid=facecap --regid=facecap --init-groups -- "$@"; }
as_facecap facecapd --board /etc/facecap/board.yaml --check-config --offline > offline.txt 2>&1 ||
    { cat offline.txt >&2; fail "facecapd --check-config --offline failed"; }
say "facecapd --check-config --offline: passes"
if as_facecap facecapd --board /etc/facecap/board.yaml --check-config > probe.txt 2>&1; then
    cat probe.txt >&2
    fail "facecapd --check-config passed without a camera or GPIO chip"
fi
grep -qi camera probe.txt || { cat probe.txt >&2; fail "--check-config does not name the missing camera"; }
grep -q pinctrl-bcm2711 probe.txt || { cat probe.txt >&2; fail "--check-config does not name the missing GPIO chip"; }
say "facecapd --check-config: fails, naming: $(grep -i -e camera -e pinctrl probe.txt | tr '\n' ' ')"

# Removal: prerm and postrm run; purge drops the board link and keeps the models and sessions.
dpkg --purge facecap-host facecap > purge.txt 2>&1 || { cat purge.txt >&2; fail "dpkg --purge failed"; }
[ ! -e /etc/facecap/board.yaml ] && [ ! -L /etc/facecap/board.yaml ] || fail "purge left /etc/facecap/board.yaml"
[ -f /var/lib/facecap/models/default.fcm ] || fail "purge removed the model"
say "dpkg --purge: board link gone, /var/lib/facecap/models kept"
