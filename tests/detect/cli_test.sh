#!/usr/bin/env bash
# carm-xray-sim -> carm-detect end to end: a folder of rendered views plus one image with
# no board; the run must label the board views, name the bad file and go on, and write
# nothing when no view is usable.
set -euo pipefail
bin="$1"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
"$bin/carm-xray-sim" -o "$tmp/sim" --views 0:0,20:-10 --supersample 1 >/dev/null
"$bin/carm-board" --json "$tmp/board.json" --svg "$tmp/board.svg" >/dev/null
# A board file that is not JSON is refused.
"$bin/carm-xray-sim" -o "$tmp/blank" --views 0:0 --supersample 1 --board /dev/null >/dev/null 2>&1 && {
  echo "FAIL: --board /dev/null should be refused"; exit 1; } || true
mkdir -p "$tmp/in"
cp "$tmp/sim"/view_00*.png "$tmp/in/"
head -c 100 /dev/urandom > "$tmp/junk.png"
out="$("$bin/carm-detect" "$tmp/in" --phantom "$tmp/board.json" --alpha 0 --beta 0 --sid 1000 \
        -o "$tmp/det.json" --draw "$tmp/draw")"
echo "$out"
grep -q "view_000.png: [0-9]* points" <<<"$out" || { echo "FAIL: no progress line for view 0"; exit 1; }
grep -q '"format": "carm-dataset"' "$tmp/det.json" || { echo "FAIL: no dataset written"; exit 1; }
[ "$(grep -c '"alpha_deg"' "$tmp/det.json")" = 2 ] || { echo "FAIL: expected 2 views"; exit 1; }
[ -f "$tmp/draw/view_000_detect.png" ] || { echo "FAIL: no overlay"; exit 1; }
# Angles per image from the renderer's dataset: the views keep their own orientations.
"$bin/carm-detect" "$tmp/in" --angles-from "$tmp/sim/dataset.json" -o "$tmp/det2.json" >/dev/null
grep -q '"alpha_deg": 20' "$tmp/det2.json" || { echo "FAIL: --angles-from not applied"; exit 1; }
# An unreadable file is refused by name, exit 1.
if "$bin/carm-detect" "$tmp/junk.png" --alpha 0 --beta 0 --sid 1000 -o "$tmp/none.json" 2>"$tmp/err"; then
  echo "FAIL: junk accepted"; exit 1
fi
grep -q "junk.png" "$tmp/err" || { echo "FAIL: error does not name the file"; cat "$tmp/err"; exit 1; }
# A readable image without a board: per-view message, nothing written, exit 1.
{ printf 'P5\n64 64\n255\n'; head -c 4096 /dev/zero | tr '\0' 'x'; } > "$tmp/empty.pgm"
if "$bin/carm-detect" "$tmp/empty.pgm" --alpha 0 --beta 0 --sid 1000 -o "$tmp/e.json" >"$tmp/o2"; then
  echo "FAIL: a view without a board produced a dataset"; exit 1
fi
grep -q "empty.pgm: no usable board" "$tmp/o2" || { echo "FAIL: no per-view message"; cat "$tmp/o2"; exit 1; }
[ ! -e "$tmp/e.json" ] || { echo "FAIL: a file was written"; exit 1; }
# Image intensifier: --dewarp marks the dataset; without it there is no such key.
"$bin/carm-xray-sim" -o "$tmp/ii" --views 10:5 --supersample 1 --intensifier >/dev/null
grep -q '"intensifier"' "$tmp/ii/truth.json" || { echo "FAIL: no distortion in truth.json"; exit 1; }
out="$("$bin/carm-detect" "$tmp/ii" --angles-from "$tmp/ii/dataset.json" --dewarp -o "$tmp/dw.json")"
grep -q "dewarp: homography rms" <<<"$out" || { echo "FAIL: no dewarp report"; echo "$out"; exit 1; }
grep -q '"dewarped": true' "$tmp/dw.json" || { echo "FAIL: dataset not marked dewarped"; exit 1; }
! grep -q '"dewarped"' "$tmp/det.json" || { echo "FAIL: flat-panel dataset marked"; exit 1; }
echo "PASS"
