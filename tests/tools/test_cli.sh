#!/usr/bin/env bash
# The host CLI end to end on real data: adapt, train (deterministic), track with a corrupt frame in the
# sequence (reported and skipped), eval. Usage: test_cli.sh FACECAP_BIN WORKDIR
set -euo pipefail
bin="$1"; work="$2"
data="${FACECAP_DATA:?FACECAP_DATA not set}"
if [ ! -d "$data/talking_face/images" ]; then
  if [ "${FACECAP_REQUIRE_DATA:-}" = 1 ]; then echo "FAIL: $data/talking_face missing"; exit 1; fi
  echo "SKIPPED: $data/talking_face not found"; exit 0
fi
rm -rf "$work"; mkdir -p "$work"
fail() { echo "FAIL: $*"; exit 1; }

"$bin" adapt --sequence "$data/talking_face" --frames 0:500:50 --out "$work/fit" > "$work/adapt.log"
[ -f "$work/fit/franck_00450.gsa" ] || fail "adapt wrote no GSA"
[ -f "$work/fit/overlays/franck_00000.jpg" ] || fail "adapt wrote no overlay"
head -1 "$work/fit/vertices.csv" | grep -q '^image,v0x,v0y,.*,v112x,v112y$' || fail "vertices.csv header"
[ "$(wc -l < "$work/fit/vertices.csv")" -eq 11 ] || fail "vertices.csv rows"
"$bin" gsa "$work/fit/franck_00000.gsa" | grep -q '# END OF FILE' || fail "gsa round trip"

"$bin" train --sequence "$data/talking_face" --fits "$work/fit" --frames 0:500:50 --name tf --out "$work/a.fcm" > /dev/null 2>&1
"$bin" train --sequence "$data/talking_face" --fits "$work/fit" --frames 0:500:50 --name tf --out "$work/b.fcm" > /dev/null 2>&1
cmp -s "$work/a.fcm" "$work/b.fcm" || fail "training is not deterministic"

# A sequence of 12 real frames with frame 5 replaced by a corrupt JPEG.
mkdir -p "$work/seq/images" "$work/seq/points"
for i in $(seq 0 11); do
  s=$(printf franck_%05d "$i")
  ln -s "$data/talking_face/images/$s.jpg" "$work/seq/images/$s.jpg"
  ln -s "$data/talking_face/points/$s.pts" "$work/seq/points/$s.pts"
done
rm "$work/seq/images/franck_00005.jpg"
head -c 3000 "$data/talking_face/images/franck_00005.jpg" > "$work/seq/images/franck_00005.jpg"
"$bin" track --sequence "$work/seq" --model "$work/a.fcm" --out "$work/trk" --gsa > "$work/track.log" 2> "$work/track.err"
grep -q "franck_00005.*skipped" "$work/track.err" || fail "corrupt frame not reported: $(cat "$work/track.err")"
grep -q "^franck_00005,error," "$work/trk/params.csv" || fail "corrupt frame row"
grep -q "^franck_00006,tracking," "$work/trk/params.csv" || fail "tracking did not go on after the corrupt frame"
[ -f "$work/trk/gsa/franck_00011.gsa" ] || fail "no gsa output"
# --au-limit keeps every AU of every tracked frame within the limit; without it some AU goes beyond.
"$bin" track --sequence "$work/seq" --model "$work/a.fcm" --out "$work/trk_lim" --au-limit 0.02 > /dev/null 2>&1
/usr/bin/python3 - "$work/trk/params.csv" "$work/trk_lim/params.csv" <<'PY' || fail "--au-limit"
import csv, sys
def aus(path):
    rows = list(csv.DictReader(open(path)))
    names = [k for k in rows[0] if k.startswith("AUV")]
    assert names, "no AU columns in " + path
    return [abs(float(r[n])) for r in rows if r["state"] == "tracking" for n in names]
free, limited = aus(sys.argv[1]), aus(sys.argv[2])
assert max(free) > 0.02, max(free)
assert len(limited) == len(free) and max(limited) <= 0.02, max(limited)
PY
set +e
"$bin" track --sequence "$work/seq" --model "$work/a.fcm" --out "$work/x" --au-limit -1 2> "$work/lim.err"
rc=$?
set -e
[ $rc -ne 0 ] && grep -q -- "--au-limit" "$work/lim.err" || fail "negative --au-limit: rc $rc $(cat "$work/lim.err")"
set +e
"$bin" eval --sequence "$work/seq" --track "$work/trk" --json "$work/eval.json" > "$work/eval.log"
rc=$?
set -e
[ $rc -eq 1 ] || fail "eval must fail (exit 1) with a missing frame, got $rc"
grep -q '"missing": 1' "$work/eval.json" || fail "eval missing count"
/usr/bin/python3 -c "import json,sys; d=json.load(open('$work/eval.json')); assert d['frames']==12 and d['mean']<0.03, d" || fail "eval values"

# Bad input gets a clear message naming the file, exit code 2.
echo "garbage" > "$work/bad.fcm"
set +e
"$bin" track --sequence "$work/seq" --model "$work/bad.fcm" --out "$work/x" 2> "$work/bad.err"
rc=$?
set -e
[ $rc -eq 2 ] && grep -q "bad.fcm: not a facecap model bundle" "$work/bad.err" || fail "bad bundle message: $(cat "$work/bad.err")"
echo "PASS"
