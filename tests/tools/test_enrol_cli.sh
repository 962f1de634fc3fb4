#!/usr/bin/env bash
# `facecap pick` and `facecap enrol` end to end on real frames with no landmark file in the sequence: pick
# writes a list that enrol reads, a corrupt frame is skipped, a frame without a face is reported and not
# written, the fit folder trains a bundle, a session training take (Y4M) is read, bad input gets a clear message.
# Usage: test_enrol_cli.sh FACECAP_BIN GENERIC_BUNDLE WORKDIR
set -euo pipefail
bin="$1"; generic="$2"; work="$3"
data="${FACECAP_DATA:?FACECAP_DATA not set}"
skip() {
  if [ "${FACECAP_REQUIRE_DATA:-}" = 1 ]; then echo "FAIL: $*"; exit 1; fi
  echo "SKIPPED: $*"; exit 0
}
[ -d "$data/talking_face/images" ] || skip "$data/talking_face missing"
[ -f "$generic" ] || skip "generic model $generic not built (target generic_model)"
rm -rf "$work"; mkdir -p "$work/seq/images"
fail() { echo "FAIL: $*"; exit 1; }

# 60 real frames without their landmark files, a corrupt JPEG and a black frame (no face).
for i in $(seq 0 59); do
  s=$(printf franck_%05d "$i")
  ln -s "$data/talking_face/images/$s.jpg" "$work/seq/images/$s.jpg"
done
head -c 3000 "$data/talking_face/images/franck_00060.jpg" > "$work/seq/images/franck_00060.jpg"
{ printf 'P5\n720 576\n255\n'; head -c $((720 * 576)) /dev/zero; } > "$work/seq/images/franck_00061.pgm"

"$bin" pick --sequence "$work/seq" --count 8 --out "$work/picks.txt" --report "$work/picks.csv" 2> "$work/pick.err" \
  || fail "pick failed: $(cat "$work/pick.err")"
grep -q "franck_00060.*skipped" "$work/pick.err" || fail "corrupt frame not reported by pick: $(cat "$work/pick.err")"
[ "$(wc -l < "$work/picks.txt")" -eq 8 ] || fail "pick wrote $(wc -l < "$work/picks.txt") stems, not 8"
[ "$(sort -u "$work/picks.txt" | wc -l)" -eq 8 ] || fail "pick wrote a stem twice"
grep -q "^franck_00061,.*,1,0$" "$work/picks.csv" || fail "the black frame is not flagged blurred: $(grep 00061 "$work/picks.csv")"

# The picks plus the black frame: the black frame is reported, the others fitted, written and trainable.
cp "$work/picks.txt" "$work/list.txt"; echo franck_00061 >> "$work/list.txt"
"$bin" enrol --sequence "$work/seq" --list "$work/list.txt" --generic "$generic" --out "$work/fit" --rounds 1 --folds 4 \
  --model "$work/actor.fcm" > "$work/enrol.log" 2> "$work/enrol.err" || fail "enrol failed: $(tail -3 "$work/enrol.err")"
grep -q "franck_00061: not fitted:" "$work/enrol.err" || fail "unfittable frame not reported: $(tail -3 "$work/enrol.err")"
[ ! -f "$work/fit/franck_00061.gsa" ] || fail "a GSA was written for the unfittable frame"
[ "$(wc -l < "$work/fit/fitted.txt")" -eq 8 ] || fail "fitted.txt: $(cat "$work/fit/fitted.txt")"
while read -r s; do
  "$bin" gsa "$work/fit/$s.gsa" | grep -q '# END OF FILE' || fail "bad GSA for $s"
done < "$work/picks.txt"
grep -q "^franck_00061,0," "$work/fit/report.csv" || fail "report.csv row of the unfittable frame"
[ -f "$work/actor.fcm" ] || fail "no actor bundle"
"$bin" train --sequence "$work/seq" --fits "$work/fit" --list "$work/fit/fitted.txt" --out "$work/b.fcm" > /dev/null 2>&1 \
  || fail "train does not read the enrol fit folder"
"$bin" track --sequence "$work/seq" --frames 0:20 --model "$work/b.fcm" --init auto --out "$work/trk" > /dev/null 2>&1 \
  || fail "track with the enrolled bundle failed"
[ "$(grep -c ',tracking,' "$work/trk/params.csv")" -eq 20 ] || fail "frames 0-19 not all tracking"

# A session folder with a training take (docs/sessions.md: training/frames.y4m, mono, stems frames_NNNNN):
# 12 textured frames and 3 flat ones (frames 3, 7, 11); the flat ones are blurred and never picked.
mkdir -p "$work/session/training"
/usr/bin/python3 - "$work/session/training/frames.y4m" <<'PY'
import random, sys
w, h = 160, 120
rnd = random.Random(7)
with open(sys.argv[1], "wb") as f:
    f.write(b"YUV4MPEG2 W%d H%d F25:1 Ip A1:1 Cmono\n" % (w, h))
    for i in range(15):
        f.write(b"FRAME\n")
        f.write(bytes([128]) * (w * h) if i % 4 == 3 else bytes(rnd.randrange(256) for _ in range(w * h)))
PY
"$bin" pick --session "$work/session" --count 5 --out "$work/session_picks.txt" 2> "$work/session_pick.err" \
  || fail "pick --session failed: $(cat "$work/session_pick.err")"
[ "$(wc -l < "$work/session_picks.txt")" -eq 5 ] || fail "pick --session wrote $(wc -l < "$work/session_picks.txt") stems"
! grep -vq "^frames_000[0-9][0-9]$" "$work/session_picks.txt" || fail "session stems: $(cat "$work/session_picks.txt")"
! grep -Eq "^frames_000(03|07|11)$" "$work/session_picks.txt" || fail "a flat frame was picked: $(cat "$work/session_picks.txt")"
grep -q "3 blurred" "$work/session_pick.err" || fail "flat frames not counted as blurred: $(cat "$work/session_pick.err")"

# Bad input: a clear message naming the path, exit code 1 (a runtime error; docs/architecture.md "Exit codes").
expect_error() {  # PATTERN COMMAND...
  local pat="$1"; shift
  set +e; "$@" > /dev/null 2> "$work/bad.err"; local rc=$?; set -e
  [ $rc -eq 1 ] && grep -q "$pat" "$work/bad.err" || fail "expected exit 1 and '$pat', got $rc: $(cat "$work/bad.err")"
}
mkdir -p "$work/empty_session"
expect_error "empty_session: no training take" "$bin" pick --session "$work/empty_session" --count 5
expect_error "not a session directory" "$bin" pick --session "$work/nowhere" --count 5
echo franck_00061 > "$work/black.txt"
expect_error "only 0 of 1 frames could be fitted" "$bin" enrol --sequence "$work/seq" --list "$work/black.txt" \
  --generic "$generic" --out "$work/fit2"
expect_error "bad.fcm: not a facecap model bundle" bash -c "echo garbage > '$work/bad.fcm'; '$bin' enrol --sequence '$work/seq' --list '$work/picks.txt' --generic '$work/bad.fcm' --out '$work/fit3'"
echo "PASS"
