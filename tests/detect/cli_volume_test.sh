#!/usr/bin/env bash
# A 3-D bead phantom end to end: carm-board --volume -> carm-xray-sim --board ->
# carm-detect --phantom, every detected bead against the renderer's true projection of its
# id; the refusals: no pixel pitch, --dewarp, --volume with --plate.
set -euo pipefail
bin="$1"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
"$bin/carm-board" --volume --json "$tmp/vol.json" >/dev/null
"$bin/carm-xray-sim" -o "$tmp/sim" --board "$tmp/vol.json" --views 0:0,30:20,-30:-45,10:-30 \
  --supersample 2 >/dev/null
out="$("$bin/carm-detect" "$tmp/sim" --phantom "$tmp/vol.json" --angles-from "$tmp/sim/dataset.json" \
        -o "$tmp/det.json" 2>&1)"
echo "$out"
grep -q "view_000.png: 18 beads.*camera refit rms" <<<"$out" || { echo "FAIL: view 0 not labelled with 18 beads"; exit 1; }
# Every detected bead within 0.3 px of its true projection (same id; the nearest other bead
# is >= 12 px away), every view kept with at least 16 beads.
python3 "$(dirname "$0")/points_near_truth.py" "$tmp/sim/dataset.json" "$tmp/det.json" 4 16 0.3
# A PNG has no pixel pitch: without --angles-from the labeller has no nominal camera; each
# view is refused saying so, exit 1, nothing written.
if "$bin/carm-detect" "$tmp/sim/view_000.png" --alpha 0 --beta 0 --sid 1000 --phantom "$tmp/vol.json" \
     -o "$tmp/nopitch.json" 2>"$tmp/err"; then
  echo "FAIL: labelled without a pixel pitch"; exit 1
fi
grep -q "no pixel pitch" "$tmp/err" || { cat "$tmp/err"; echo "FAIL: the missing pitch not named"; exit 1; }
[ ! -e "$tmp/nopitch.json" ] || { echo "FAIL: output written on refusal"; exit 1; }
# --dewarp is a homography fit, which a 3-D phantom does not follow: refused, exit 1.
if "$bin/carm-detect" "$tmp/sim" --phantom "$tmp/vol.json" --angles-from "$tmp/sim/dataset.json" \
     --dewarp -o "$tmp/dw.json" 2>"$tmp/err"; then
  echo "FAIL: --dewarp accepted for a 3-D phantom"; exit 1
fi
grep -q "dewarp fits one homography" "$tmp/err" || { cat "$tmp/err"; echo "FAIL: --dewarp not explained"; exit 1; }
[ ! -e "$tmp/dw.json" ] || { echo "FAIL: output written on refusal"; exit 1; }
# --volume and --plate together: a usage error, exit 2.
set +e
"$bin/carm-board" --volume --plate marker --json "$tmp/both.json" >/dev/null 2>&1
rc=$?
set -e
[ "$rc" = 2 ] || { echo "FAIL: --volume --plate: exit $rc, expected 2"; exit 1; }
echo "PASS"
