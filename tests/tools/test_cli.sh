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
code() { set +e; "$@" > "$work/code.out" 2> "$work/code.err"; echo $?; set -e; }

"$bin" adapt --sequence "$data/talking_face" --frames 0:500:50 --out "$work/fit" > "$work/adapt.log"
[ -f "$work/fit/franck_00450.gsa" ] || fail "adapt wrote no GSA"
[ -f "$work/fit/overlays/franck_00000.jpg" ] || fail "adapt wrote no overlay"
head -1 "$work/fit/vertices.csv" | grep -q '^image,v0x,v0y,.*,v112x,v112y$' || fail "vertices.csv header"
[ "$(wc -l < "$work/fit/vertices.csv")" -eq 11 ] || fail "vertices.csv rows"
"$bin" gsa "$work/fit/franck_00000.gsa" | grep -q '# END OF FILE' || fail "gsa round trip"

# Deterministic with SOURCE_DATE_EPOCH (the bundle's `created` date); without it `created` is the time of training.
SOURCE_DATE_EPOCH=1766000000 "$bin" train --sequence "$data/talking_face" --fits "$work/fit" --frames 0:500:50 --name tf --out "$work/a.fcm" > /dev/null 2>&1
SOURCE_DATE_EPOCH=1766000000 "$bin" train --sequence "$data/talking_face" --fits "$work/fit" --frames 0:500:50 --name tf --out "$work/b.fcm" > /dev/null 2>&1
cmp -s "$work/a.fcm" "$work/b.fcm" || fail "training is not deterministic"
created() { grep -a -o '20[0-9][0-9]-[01][0-9]-[0-3][0-9]T[0-9:]*Z' "$1" | head -1; }
[ "$(created "$work/a.fcm")" = 2025-12-17T19:33:20Z ] || fail "created with SOURCE_DATE_EPOCH: $(created "$work/a.fcm")"
day=$(date -u +%F)
env -u SOURCE_DATE_EPOCH "$bin" train --sequence "$data/talking_face" --fits "$work/fit" --frames 0:500:50 --name tf --out "$work/c.fcm" > /dev/null 2>&1
case "$(created "$work/c.fcm")" in "$day"T*|"$(date -u +%F)"T*) ;; *) fail "created without SOURCE_DATE_EPOCH: '$(created "$work/c.fcm")', today $day";; esac
set +e
SOURCE_DATE_EPOCH=yesterday "$bin" train --sequence "$data/talking_face" --fits "$work/fit" --frames 0:500:50 --out "$work/d.fcm" > /dev/null 2> "$work/sde.err"
rc=$?
set -e
[ $rc -eq 1 ] && grep -q "SOURCE_DATE_EPOCH: 'yesterday'" "$work/sde.err" || fail "bad SOURCE_DATE_EPOCH: rc $rc $(cat "$work/sde.err")"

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
# Progress on stderr: plain lines when it is not a terminal (every 10 %, then the total with the rate) ...
grep -q "^track: 2/12 frames, [0-9.]* frames/s, ETA [0-9]* s$" "$work/track.err" || fail "progress lines: $(cat "$work/track.err")"
grep -q "^track: 12/12 frames, [0-9.]* frames/s$" "$work/track.err" || fail "last progress line: $(cat "$work/track.err")"
# ... redrawn in place on one line on a terminal (script(1) gives the command a pseudo-terminal).
script -q -e -c "'$bin' track --sequence '$work/seq' --model '$work/a.fcm' --out '$work/trk_tty' > /dev/null" /dev/null \
  < /dev/null > "$work/tty.out" 2>&1 || fail "track on a terminal: $(cat "$work/tty.out")"
grep -q $'\r\033\[Ktrack: 12/12 frames' "$work/tty.out" || fail "no in-place progress on a terminal: $(od -c "$work/tty.out" | head)"
cmp -s "$work/trk/params.csv" "$work/trk_tty/params.csv" || fail "params.csv differs with a terminal"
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

# eval --session (scored end to end in the facecapd tests): a folder without frames.csv is named; one source.
rc=$(code "$bin" eval --sequence "$work/seq" --session "$work/trk" --json "$work/s.json")
[ "$rc" -eq 1 ] && grep -q "$work/trk/frames.csv: cannot open" "$work/code.err" || fail "eval --session of no session: rc $rc $(cat "$work/code.err")"
rc=$(code "$bin" eval --sequence "$work/seq" --json "$work/s.json")
[ "$rc" -ne 0 ] && grep -q "give one of --track and --session" "$work/code.err" || fail "eval without a source: rc $rc $(cat "$work/code.err")"

# A stem with a double quote (and a backslash) stays valid JSON.
mkdir -p "$work/q/images" "$work/q/points"
for i in 0 1 2; do
  s=$(printf franck_%05d "$i")
  ln -s "$data/talking_face/images/$s.jpg" "$work/q/images/q\"u\\ote_$i.jpg"
  ln -s "$data/talking_face/points/$s.pts" "$work/q/points/q\"u\\ote_$i.pts"
done
"$bin" track --sequence "$work/q" --model "$work/a.fcm" --out "$work/qtrk" > /dev/null 2>&1 || fail "track of the quoted stems"
"$bin" eval --sequence "$work/q" --track "$work/qtrk" --json "$work/q.json" > /dev/null || fail "eval of the quoted stems"
/usr/bin/python3 -c "import json; d=json.load(open('$work/q.json')); assert d['frames']==3 and 'q\"u\\\\ote_2' in d['per_frame'], d" \
  || fail "eval JSON with a quoted stem: $(cat "$work/q.json")"

# Plots over time (tools.plot_picture renders them in chromium): eval --svg, and plot --track for a take
# without ground truth. Every 5th Talking Face frame, so 5 frames per second of the 25 fps take.
"$bin" track --sequence "$data/talking_face" --frames 0:500:5 --model "$work/a.fcm" --out "$work/trk100" > /dev/null 2>&1 \
  || fail "track of every 5th frame"
mkdir -p "$work/plots"
"$bin" eval --sequence "$data/talking_face" --frames 0:500:5 --track "$work/trk100" --json "$work/trk100.json" \
  --svg "$work/plots/eval.svg" --fps 5 > /dev/null || fail "eval --svg"
"$bin" plot --track "$work/trk100" --svg "$work/plots/plot.svg" --fps 5 > "$work/plot.log" || fail "plot --track"
grep -q "plot: wrote .*plot.svg (15 panels, 100 frames)" "$work/plot.log" || fail "plot: $(cat "$work/plot.log")"
[ "$(grep -c "class='panel-title'" "$work/plots/plot.svg")" -eq 15 ] || fail "plot panels"
[ "$(grep -c "class='panel-title'" "$work/plots/eval.svg")" -eq 16 ] || fail "eval --svg panels"
grep -q "text-anchor='middle'>18<" "$work/plots/plot.svg" && grep -q ">time (s)<" "$work/plots/plot.svg" || fail "time axis: no 18 s tick"
grep -q "class='threshold'[^>]*>0.08<" "$work/plots/eval.svg" || fail "eval --svg threshold lines"
[ "$(code "$bin" plot --track "$work/seq")" -eq 1 ] && grep -q "seq/params.csv: cannot open" "$work/code.err" \
  || fail "plot without params.csv: $(cat "$work/code.err")"

# Rows are written as they are tracked: a run killed part way leaves the complete rows it did.
"$bin" track --sequence "$data/talking_face" --model "$work/a.fcm" --out "$work/killed" > /dev/null 2>&1 &
pid=$!
for _ in $(seq 600); do
  [ "$(wc -l < "$work/killed/params.csv" 2> /dev/null || echo 0)" -ge 6 ] && break
  sleep 0.1
done
kill -9 $pid 2> /dev/null || fail "track ended before it could be interrupted"
wait $pid 2> /dev/null || true
rows=$(($(wc -l < "$work/killed/params.csv") - 1))
[ "$rows" -ge 5 ] && [ "$rows" -lt 500 ] || fail "interrupted track left $rows rows"
/usr/bin/python3 - "$work/killed" "$rows" <<'PY' || fail "rows of the interrupted track"
import csv, sys
d, n = sys.argv[1], int(sys.argv[2])
p = list(csv.reader(open(d + "/params.csv")))
v = list(csv.reader(open(d + "/vertices.csv")))
assert all(len(r) == len(p[0]) for r in p), "a cut params.csv row"
assert [r[0] for r in p[1:]] == ["franck_%05d" % i for i in range(n)], [r[0] for r in p[1:]]
assert len(v) - 1 >= n and all(len(r) == len(v[0]) for r in v), "vertices.csv rows"
PY

# Exit codes (docs/architecture.md): 0 ok, 1 runtime error, 2 usage error. Bad input gets a clear message
# naming the file.
echo "garbage" > "$work/bad.fcm"
[ "$(code "$bin" track --sequence "$work/seq" --model "$work/bad.fcm" --out "$work/x")" -eq 1 ] \
  && grep -q "bad.fcm: not a facecap model bundle" "$work/code.err" || fail "bad bundle message: $(cat "$work/code.err")"
[ "$(code "$bin" --version)" -eq 0 ] && grep -qx "facecap [0-9]*\.[0-9]*\.[0-9]*" "$work/code.out" || fail "--version: $(cat "$work/code.out")"
[ "$(code "$bin")" -eq 2 ] && grep -q "subcommand is required" "$work/code.err" || fail "no sub-command: $(cat "$work/code.err")"
[ "$(code "$bin" track --bogus)" -eq 2 ] || fail "unknown option: $(cat "$work/code.err")"
[ "$(code "$bin" train --sequence x --fits y --out z --steps 0)" -eq 2 ] || fail "invalid value: $(cat "$work/code.err")"
[ "$(code "$bin" track --help)" -eq 0 ] && grep -q -- "--model" "$work/code.out" || fail "--help"

# A Y4M whose last frame is cut: the complete frames are kept and the cut is reported. Luma of real frames
# (the JPEG files' bytes as 64x48 planes: any bytes are valid luma), three whole frames and a cut fourth.
{ printf 'YUV4MPEG2 W64 H48 F25:1 Ip Cmono\n'
  for i in 0 1 2; do printf 'FRAME\n'; head -c 3072 "$data/talking_face/images/$(printf franck_%05d $((i * 100))).jpg"; done
  printf 'FRAME\n'; head -c 1000 "$data/talking_face/images/franck_00300.jpg"; } > "$work/cut.y4m"
[ "$(code "$bin" pick --sequence "$work/cut.y4m" --count 3 --out "$work/cut_picks.txt")" -eq 0 ] || fail "pick on a cut y4m: $(cat "$work/code.err")"
grep -q "cut.y4m: frame 3 is cut (1000 of 3072 bytes); keeping the 3 complete frames" "$work/code.err" || fail "cut not reported: $(cat "$work/code.err")"
[ "$(sort "$work/cut_picks.txt" | tr '\n' ' ')" = "cut_00000 cut_00001 cut_00002 " ] || fail "cut y4m picks: $(cat "$work/cut_picks.txt")"
echo "PASS"
