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
say "facecapd --check-config: fails: $(grep FAILED probe.txt | tr -s " " | tr "\n" ";")"

# Removal: prerm and postrm run; purge drops the board link and keeps the models and sessions.
cp /usr/share/facecap/boards/rpi4.yaml old-board.yaml
dpkg --purge facecap-host facecap > purge.txt 2>&1 || { cat purge.txt >&2; fail "dpkg --purge failed"; }
[ ! -e /etc/facecap/board.yaml ] && [ ! -L /etc/facecap/board.yaml ] || fail "purge left /etc/facecap/board.yaml"
[ -f /var/lib/facecap/models/default.fcm ] || fail "purge removed the model"
say "dpkg --purge: board link gone, /var/lib/facecap/models kept"

# Upgrades from a version that shipped /etc/facecap/board.yaml as a conffile (a stand-in package 0.1.0 with
# just that file): left unedited it becomes the link, edited it stays; neither prompts (stdin is closed).
old_package() { # old_package EDIT(yes|no)
    rm -rf old && mkdir -p old/DEBIAN old/etc/facecap
    printf 'Package: facecap\nVersion: 0.1.0\nArchitecture: amd64\nMaintainer: t <t@localhost>\nDescription: old\n' > old/DEBIAN/control
    echo /etc/facecap/board.yaml > old/DEBIAN/conffiles
    cp old-board.yaml old/etc/facecap/board.yaml
    dpkg-deb --build old old.deb > /dev/null
    dpkg -i old.deb > old.txt 2>&1 || { cat old.txt >&2; fail "installing the stand-in 0.1.0 failed"; }
    if [ "$1" = yes ]; then echo "# edited" >> /etc/facecap/board.yaml; fi
    FACECAP_DT_MODEL=/tmp/pkg/dt-model apt-get install -y -q ./facecap_*.deb < /dev/null > upgrade.txt 2>&1 ||
        { cat upgrade.txt >&2; fail "the upgrade from 0.1.0 failed"; }
}
old_package no
[ "$(readlink /etc/facecap/board.yaml)" = /usr/share/facecap/boards/rpi4.yaml ] ||
    { cat upgrade.txt >&2; fail "an unedited old board.yaml did not become the link: $(ls -l /etc/facecap)"; }
dpkg --purge facecap > purge.txt 2>&1
old_package yes
[ -f /etc/facecap/board.yaml ] && [ ! -L /etc/facecap/board.yaml ] && tail -n1 /etc/facecap/board.yaml | grep -q '^# edited$' ||
    { cat upgrade.txt >&2; fail "an edited old board.yaml did not stay: $(ls -l /etc/facecap)"; }
say "upgrade from 0.1.0: the unedited board.yaml became the link, an edited one stayed"
