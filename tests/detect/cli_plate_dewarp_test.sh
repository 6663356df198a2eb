#!/usr/bin/env bash
# carm-xray-sim --intensifier-high-order --plate-images -> carm-detect --dewarp-plate end to
# end, at 512 x 512: the views are undistorted by their positions' plate images, the
# dataset records it, and the points land on the renderer's true projections (which
# carm-detect never sees); pairing by tags, refusals and usage errors by name.
set -euo pipefail
bin="$1"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
"$bin/carm-xray-sim" -o "$tmp/sim" --views 0:0,30:20 --size 512 --supersample 1 \
  --intensifier-high-order --plate-images >/dev/null
[ -f "$tmp/sim/plates/view_001.png" ] && [ -f "$tmp/sim/plate.json" ] || {
  echo "FAIL: no plate images"; exit 1; }
out="$("$bin/carm-detect" "$tmp/sim"/view_00*.png --angles-from "$tmp/sim/dataset.json" \
        --dewarp-plate "$tmp/sim/plate.json" --dewarp-images "$tmp/sim/plates" -o "$tmp/det.json")"
echo "$out"
grep -q "plate 1/2 .*view_000.png: [0-9]* blobs, [0-9]* labelled, degree [0-9]*, CV" <<<"$out" || {
  echo "FAIL: no plate progress line"; exit 1; }
grep -q '"dewarped": true' "$tmp/det.json" || { echo "FAIL: dataset not marked dewarped"; exit 1; }
[ "$(grep -c '"dewarp": {"method": "plate", "plate": "sim/plate.json", "plate_image": "sim/plates/view_00' "$tmp/det.json")" = 2 ] || {
  echo "FAIL: per-view dewarp records missing"; grep dewarp "$tmp/det.json"; exit 1; }
# Against the renderer's truth: the dewarped points' mean error.
python3 - "$tmp/sim/dataset.json" "$tmp/det.json" <<'PY'
import json, math, sys
truth = {v["image"]: {p[0]: p[1:] for p in v["points"]} for v in json.load(open(sys.argv[1]))["views"]}
for v in json.load(open(sys.argv[2]))["views"]:
    t = truth[v["image"].split("/")[-1]]
    e = [math.hypot(p[1] - t[p[0]][0], p[2] - t[p[0]][1]) for p in v["points"]]
    mean = sum(e) / len(e)
    print(f"{v['image']}: {len(e)} points, mean error {mean:.3f} px, max {max(e):.3f} px")
    # Measured 0.02-0.03 px mean at 1024 px (docs/detection.md); without a dewarp 1.6-1.8.
    if len(e) < 100 or mean > 0.1 or max(e) > 0.6:
        sys.exit("FAIL: dewarped points off the truth")
PY
# The bead phantoms behind the same intensifier: the plate dewarp undistorts the sphere
# plate's labelled beads and the 3-D phantom's blobs before its camera fit (1024 px: the
# 3-D phantom's block fills the field).
here="$(cd "$(dirname "$0")" && pwd)"
"$bin/carm-board" --plate marker --json "$tmp/sphere_plate.json" >/dev/null
"$bin/carm-board" --volume --json "$tmp/volume.json" >/dev/null
for phantom in sphere_plate volume; do
  "$bin/carm-xray-sim" -o "$tmp/$phantom" --board "$tmp/$phantom.json" --views 30:20 \
    --supersample 1 --intensifier-high-order --plate-images >/dev/null
  "$bin/carm-detect" "$tmp/$phantom/view_000.png" --phantom "$tmp/$phantom.json" \
    --angles-from "$tmp/$phantom/dataset.json" --dewarp-plate "$tmp/$phantom/plate.json" \
    --dewarp-images "$tmp/$phantom/plates" -o "$tmp/${phantom}_det.json" >/dev/null
  # Undistorted beads within 0.25 px of their true projections (without the dewarp they
  # are 1-6 px off); at least 15 of the plate's 25 and 12 of the volume's 18.
  min=15; [ $phantom = volume ] && min=12
  python3 "$here/points_near_truth.py" "$tmp/$phantom/dataset.json" "$tmp/${phantom}_det.json" \
    1 $min 0.25 || { echo "FAIL: $phantom behind the intensifier"; exit 1; }
done
# Paired by tags when the names differ: DICOM plate images carry alpha/beta/SID.
"$bin/carm-xray-sim" -o "$tmp/dcm" --views 0:0 --size 512 --supersample 1 --dicom \
  --intensifier-high-order >/dev/null
mkdir "$tmp/noplate"
cp "$tmp/sim/plates/view_000.png" "$tmp/noplate/other.png"
if "$bin/carm-detect" "$tmp/dcm/view_000.dcm" --dewarp-plate "$tmp/sim/plate.json" \
     --dewarp-images "$tmp/noplate" -o "$tmp/x.json" 2>"$tmp/err"; then
  echo "FAIL: a view without a plate image was accepted"; exit 1
fi
grep -q "view_000.dcm (alpha 0.00, beta 0.00, SID 1000.0): no plate image in .* was taken at this position" "$tmp/err" || {
  echo "FAIL: the missing pairing is not named"; cat "$tmp/err"; exit 1; }
# Usage errors, exit 2.
set +e
"$bin/carm-detect" "$tmp/sim/view_000.png" --dewarp-plate "$tmp/sim/plate.json" -o "$tmp/y.json" 2>"$tmp/err"
[ $? = 2 ] && grep -q "go together" "$tmp/err" || { echo "FAIL: --dewarp-plate alone"; cat "$tmp/err"; exit 1; }
"$bin/carm-detect" "$tmp/sim/view_000.png" --dewarp --dewarp-plate "$tmp/sim/plate.json" \
  --dewarp-images "$tmp/sim/plates" -o "$tmp/y.json" 2>"$tmp/err"
[ $? = 2 ] && grep -q "one dewarp at a time" "$tmp/err" || { echo "FAIL: two dewarps"; cat "$tmp/err"; exit 1; }
# A bad plate file: exit 1, the field named, nothing written.
echo '{"format": "carm-dewarp-plate", "version": 1, "lattice": "round"}' > "$tmp/bad.json"
"$bin/carm-detect" "$tmp/sim/view_000.png" --angles-from "$tmp/sim/dataset.json" \
  --dewarp-plate "$tmp/bad.json" --dewarp-images "$tmp/sim/plates" -o "$tmp/z.json" 2>"$tmp/err"
[ $? = 1 ] && grep -q "bad.json: lattice" "$tmp/err" && [ ! -e "$tmp/z.json" ] || {
  echo "FAIL: bad plate file"; cat "$tmp/err"; exit 1; }
set -e
echo "cli_plate_dewarp: ok"
