#!/usr/bin/env bash
# `facecap track` on video and PNG inputs and its overlays, end to end on 20 Talking Face frames (issue 21).
# The media are made here with the ffmpeg CLI (none is committed). Usage: test_video_cli.sh FACECAP_BIN MODEL WORKDIR
# (MODEL: the bundle tools.cli_end_to_end trains).
set -euo pipefail
bin="$1"; model="$2"; work="$3"
data="${FACECAP_DATA:?FACECAP_DATA not set}"
if [ ! -d "$data/talking_face/images" ]; then
  if [ "${FACECAP_REQUIRE_DATA:-}" = 1 ]; then echo "FAIL: $data/talking_face missing"; exit 1; fi
  echo "SKIPPED: $data/talking_face not found"; exit 0
fi
fail() { echo "FAIL: $*"; exit 1; }
[ -f "$model" ] || fail "no model $model (trained by tools.cli_end_to_end)"
command -v ffmpeg > /dev/null && command -v ffprobe > /dev/null || fail "the ffmpeg CLI is missing (Debian package ffmpeg)"
rm -rf "$work"; mkdir -p "$work"
n=20
tf="$data/talking_face"

# The JPEG sequence (libjpeg-turbo), and the same frames through ffmpeg's own JPEG decoder: a lossless FFV1 MKV and a
# folder of PNGs with the same pixels, and an H.264 MP4.
mkdir -p "$work/jpg/images" "$work/vid" "$work/png/images"
for d in jpg vid png; do ln -s "$tf/points" "$work/$d/points"; done
for i in $(seq 0 $((n - 1))); do s=$(printf franck_%05d "$i"); ln -s "$tf/images/$s.jpg" "$work/jpg/images/$s.jpg"; done
ff() { ffmpeg -nostdin -loglevel error -y -framerate 25 -start_number 0 -i "$tf/images/franck_%05d.jpg" -frames:v $n "$@"; }
ff -c:v ffv1 -pix_fmt gray "$work/vid/franck.mkv"
ff -pix_fmt gray -start_number 0 "$work/png/images/franck_%05d.png"
ff -c:v libx264 -crf 12 -pix_fmt yuv420p "$work/vid/franck.mp4"

trk() {
  local seq="$1" out="$2"; shift 2
  "$bin" track --model "$model" --sequence "$seq" --out "$out" "$@" > "$out.log" 2>&1 || fail "track $seq: $(cat "$out.log")"
}
trk "$work/jpg" "$work/t_jpg" --overlay "$work/t_jpg/overlay.mp4"
trk "$work/vid/franck.mkv" "$work/t_mkv" --overlay "$work/t_mkv/overlay.mkv" --overlay-codec ffv1
trk "$work/png" "$work/t_png" --overlay "$work/t_png/ov"
trk "$work/vid/franck.mp4" "$work/t_mp4"
trk "$work/jpg" "$work/t_off" --smooth offline --overlay "$work/t_off/ov"

# The PNG folder and the MKV hold the same pixels through two different readers: tracking identical, bit for bit.
cmp -s "$work/t_png/params.csv" "$work/t_mkv/params.csv" || fail "PNG and MKV params.csv differ: $(diff "$work/t_png/params.csv" "$work/t_mkv/params.csv" | head -4)"
cmp -s "$work/t_png/vertices.csv" "$work/t_mkv/vertices.csv" || fail "PNG and MKV vertices.csv differ"
# Against the JPEG run: the same stems and states, and fits that differ only where a pixel does: ffmpeg's JPEG
# decoder rounds 1 % of the pixels by one level otherwise than libjpeg-turbo, H.264 adds its loss. Where such a
# change flips an accepted AAA step a frame's fit moves by up to ~3 px (measured 2.5 px at frame 5 of the MKV, which
# is back within 0.2 px by the next frame), so the limits are on the mean and the median, plus a cap per frame.
/usr/bin/python3 - "$work" $n <<'PY' || fail "video results differ from the JPEG run"
import csv, statistics, sys
work, n = sys.argv[1], int(sys.argv[2])
def rows(d, f):
    return list(csv.reader(open(f"{work}/{d}/{f}")))[1:]
jpg_p, jpg_v = rows("t_jpg", "params.csv"), rows("t_jpg", "vertices.csv")
assert [r[0] for r in jpg_p] == [f"franck_{i:05d}" for i in range(n)], [r[0] for r in jpg_p]
for d, median_limit in (("t_mkv", 0.05), ("t_mp4", 0.4)):
    p, v = rows(d, "params.csv"), rows(d, "vertices.csv")
    assert [r[0] for r in p] == [r[0] for r in jpg_p], (d, "stems")
    assert [r[1] for r in p] == [r[1] for r in jpg_p], (d, "states", [r[1] for r in p])
    diffs = [[abs(float(a) - float(b)) for a, b in zip(ra[1:], rb[1:])] for ra, rb in zip(v, jpg_v)]
    worst = [max(f) for f in diffs]
    mean = statistics.mean(x for f in diffs for x in f)
    med = statistics.median(worst)
    print(f"{d}: vertex difference to the JPEG run: mean {mean:.3f} px, median of the frames' largest {med:.3f} px, "
          f"largest {max(worst):.3f} px")
    assert mean <= 0.15 and med <= median_limit and max(worst) <= 4.0, d
PY

# Overlays: an H.264 MP4 and an FFV1 MKV of every frame at the sequence's size, JPEG folders named by the stems.
probe() { ffprobe -v error -count_frames -select_streams v:0 -show_entries stream=codec_name,width,height,nb_read_frames -of csv=p=0 "$1"; }
[ "$(probe "$work/t_jpg/overlay.mp4")" = "h264,720,576,$n" ] || fail "overlay.mp4: $(probe "$work/t_jpg/overlay.mp4")"
[ "$(probe "$work/t_mkv/overlay.mkv")" = "ffv1,720,576,$n" ] || fail "overlay.mkv: $(probe "$work/t_mkv/overlay.mkv")"
grep -q "^track: overlays $work/t_jpg/overlay.mp4 (libx264 video, $n frames)$" "$work/t_jpg.log" || fail "overlay summary: $(cat "$work/t_jpg.log")"
for d in t_png t_off; do
  [ "$(ls "$work/$d/ov" | wc -l)" -eq $n ] && [ -f "$work/$d/ov/franck_00019.jpg" ] || fail "$d overlays: $(ls "$work/$d/ov" | head)"
done
# What is drawn: the mesh (yellow while tracking) around the landmarks, and the dark caption band at the top left.
raw() { ffmpeg -nostdin -loglevel error -i "$1" -f rawvideo -pix_fmt "$2" -; }
raw "$work/t_png/ov/franck_00010.jpg" rgb24 > "$work/ov.rgb"
raw "$tf/images/franck_00010.jpg" gray > "$work/src.grey"  # the frame's luma (Talking Face frames are colour)
/usr/bin/python3 - "$work/ov.rgb" "$work/src.grey" "$tf/points/franck_00010.pts" <<'PY' || fail "overlay content"
import sys
w, h = 720, 576
ov, src = open(sys.argv[1], "rb").read(), open(sys.argv[2], "rb").read()
assert len(ov) == 3 * len(src) == w * h * 3
lines = open(sys.argv[3]).read().split("{")[1].split("}")[0].split()
xs, ys = [float(v) for v in lines[0::2]], [float(v) for v in lines[1::2]]
yellow = [(i % w, i // w) for i in range(w * h) if ov[3*i] > 170 and ov[3*i+1] > 170 and ov[3*i+2] < 110]
assert len(yellow) > 1500, f"only {len(yellow)} mesh pixels"
mx, my = 0.35 * (max(xs) - min(xs)), 0.6 * (max(ys) - min(ys))
inside = sum(1 for x, y in yellow if min(xs) - mx <= x <= max(xs) + mx and min(ys) - my <= y <= max(ys) + my)
assert inside >= 0.98 * len(yellow), f"{len(yellow) - inside} of {len(yellow)} mesh pixels far from the face"
def mean(buf, px, x0, y0, x1, y1):
    return sum(buf[px*(y*w+x)] for y in range(y0, y1) for x in range(x0, x1)) / ((x1 - x0) * (y1 - y0))
band_ov, band_src = mean(ov, 3, 0, 0, 250, 5), mean(src, 1, 0, 0, 250, 5)  # above the text
assert band_ov < 0.5 * band_src, (band_ov, band_src)
print(f"overlay: {len(yellow)} mesh pixels, all near the face; caption band {band_ov:.0f} vs {band_src:.0f}")
PY

# A frame that cannot be read keeps its place in an overlay video (a grey frame saying so).
mkdir -p "$work/bad/images"; ln -s "$tf/points" "$work/bad/points"
for i in 0 1 2 3 4 5; do s=$(printf franck_%05d "$i"); ln -s "$tf/images/$s.jpg" "$work/bad/images/$s.jpg"; done
rm "$work/bad/images/franck_00003.jpg"; head -c 2000 "$tf/images/franck_00003.jpg" > "$work/bad/images/franck_00003.jpg"
trk "$work/bad" "$work/t_bad" --overlay "$work/t_bad/ov.mkv" --overlay-codec ffv1
[ "$(probe "$work/t_bad/ov.mkv")" = "ffv1,720,576,6" ] || fail "overlay with an unreadable frame: $(probe "$work/t_bad/ov.mkv")"

# Usage errors name the option: a codec for a JPEG folder, an unknown encoder.
set +e
"$bin" track --model "$model" --sequence "$work/jpg" --out "$work/x" --overlay "$work/x/ov" --overlay-codec ffv1 > /dev/null 2> "$work/x.err"
rc1=$?
"$bin" track --model "$model" --sequence "$work/jpg" --out "$work/y" --overlay "$work/y/ov.mkv" --overlay-codec nosuch > /dev/null 2> "$work/y.err"
rc2=$?
set -e
[ $rc1 -ne 0 ] && grep -q -- "--overlay-codec ffv1: only for a video" "$work/x.err" || fail "codec for a folder: rc $rc1 $(cat "$work/x.err")"
[ $rc2 -ne 0 ] && grep -q "ov.mkv: no video encoder 'nosuch'" "$work/y.err" || fail "unknown codec: rc $rc2 $(cat "$work/y.err")"
echo "video and overlay CLI: OK"
