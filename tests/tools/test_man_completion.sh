#!/usr/bin/env bash
# Man pages of facecap and facecapd and the bash completion of facecap and facecapd: the page lists every exit code and the options, the
# install rules put pages and completion where man and bash-completion look, and the completion offers the
# programs' real sub-commands and options. Usage: test_man_completion.sh BUILD_DIR SOURCE_DIR WORKDIR
set -euo pipefail
build="$1"; src="$2"; work="$3"
rm -rf "$work"; mkdir -p "$work"
fail() { echo "FAIL: $*"; exit 1; }

for prog in facecap facecapd; do
  page="$build/man/$prog.1"
  [ -s "$page" ] || fail "$page not built (help2man missing? toolchain/install-deps.sh installs it)"
  grep -q '^\.SH "EXIT STATUS"' "$page" || fail "$prog.1 has no EXIT STATUS section"
  for code in 0 1 2; do grep -q "^\.B $code\$" "$page" || fail "$prog.1 does not list exit code $code"; done
  grep -q 'version' "$page" || fail "$prog.1 lacks --version"
  # man formats bold by overstriking when its output is not a terminal (groff 1.22, Debian 12) or with SGR
  # escapes (groff 1.23, Debian 13): strip both before matching.
  man -l -Tutf8 "$page" 2> "$work/$prog.man.err" | sed -e "s/.\x08//g" -e "s/\x1b\[[0-9;]*m//g" > "$work/$prog.txt" ||
    fail "man cannot render $prog.1: $(cat "$work/$prog.man.err")"
  grep -q "^NAME" "$work/$prog.txt" && grep -Eq "$prog +- " "$work/$prog.txt" || fail "$prog.1 NAME: $(head -5 "$work/$prog.txt")"
done
grep -q 'track' "$work/facecap.txt" || fail "facecap.1 lacks the track sub-command"
grep -q 'replay' "$work/facecap.txt" || fail "facecap.1 lacks the replay sub-command"
grep -q -- '--board' "$work/facecapd.txt" || fail "facecapd.1 lacks --board"
grep -q 'error state' "$work/facecapd.txt" || fail "facecapd.1 does not say a take ending in error exits 1"

# The install rules place them: facecapd's with the unit package (component unit), facecap's with facecap-host
# (component host).
for comp in unit host; do
  DESTDIR="$work/root" cmake --install "$build" --prefix /usr --component $comp > "$work/install.log" || fail "cmake --install --component $comp: $(tail -5 "$work/install.log")"
done
for prog in facecap facecapd; do
  [ -s "$work/root/usr/share/man/man1/$prog.1" ] || fail "$prog.1 not installed"
  [ -s "$work/root/usr/share/bash-completion/completions/$prog" ] || fail "completion for $prog not installed"
done

# Completion, as bash calls it, against the built programs.
complete_words() {  # WORD... (the last one is the word being completed)
  PATH="$build/bin:$PATH" bash -c 'source "$1"; shift; COMP_WORDS=("$@"); COMP_CWORD=$(($# - 1)); _facecap; printf "%s\n" "${COMPREPLY[@]}"' \
    _ "$src/tools/completion/facecap.bash" "$@"
}
[ "$(complete_words facecap tr | sort | tr '\n' ' ')" = "track train " ] || fail "facecap tr -> $(complete_words facecap tr)"
complete_words facecap track --mo | grep -qx -- '--model' || fail "facecap track --mo -> $(complete_words facecap track --mo)"
! complete_words facecap track --mo | grep -qx -- '--fits' || fail "train's --fits offered for track"
[ "$(complete_words facecap rep)" = "replay" ] || fail "facecap rep -> $(complete_words facecap rep)"
complete_words facecap replay --se | grep -qx -- '--session' || fail "facecap replay --se -> $(complete_words facecap replay --se)"
complete_words facecapd --bo | grep -qx -- '--board' || fail "facecapd --bo -> $(complete_words facecapd --bo)"
complete_words facecap --ver | grep -qx -- '--version' || fail "facecap --ver"
complete_words facecap track --sequence "$src/board/boards/host-s" | grep -q 'host-sim.yaml$' || fail "file names after --sequence"
echo "PASS"
