#!/usr/bin/env bash
# A bead plate end to end, as a wire board: carm-board --plate -> carm-xray-sim --board ->
# carm-detect --phantom, the detected centres against the renderer's true projections; a
# symmetric plate, a display-inverted one, and the refusals (the plate's images read as a
# 3-D phantom, --wire-mm).
set -euo pipefail
bin="$1"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
"$bin/carm-board" --plate marker --json "$tmp/plate.json" >/dev/null
"$bin/carm-board" --plate symmetric --json "$tmp/sym.json" >/dev/null
"$bin/carm-xray-sim" -o "$tmp/sim" --board "$tmp/plate.json" --views 0:0,30:-20,-45:10 \
  --supersample 2 >/dev/null
out="$("$bin/carm-detect" "$tmp/sim" --phantom "$tmp/plate.json" --angles-from "$tmp/sim/dataset.json" \
        -o "$tmp/det.json" 2>&1)"
echo "$out"
grep -q "view_000.png: 25 beads" <<<"$out" || { echo "FAIL: view 0 not labelled with 25 beads"; exit 1; }
# Every detected bead within 0.2 px of its true projection (same id), every view kept.
python3 "$(dirname "$0")/points_near_truth.py" "$tmp/sim/dataset.json" "$tmp/det.json" 3 25 0.2
# The symmetric plate, display-inverted (bright beads), labelled from its hint.
"$bin/carm-xray-sim" -o "$tmp/sym" --board "$tmp/sym.json" --views 0:0 --invert --supersample 2 >/dev/null
out="$("$bin/carm-detect" "$tmp/sym" --phantom "$tmp/sym.json" --angles-from "$tmp/sym/dataset.json" \
        -o "$tmp/sym.det.json" 2>&1)"
grep -q "view_000.png: 25 beads.*(beads bright)" <<<"$out" || { echo "FAIL: inverted symmetric plate: $out"; exit 1; }
# The plate's images against a 3-D phantom made from it (no beads at its depths): every
# view refused by name as a 3-D phantom view, exit 1, nothing written.
python3 - "$tmp/plate.json" "$tmp/vol.json" <<'PY'
import json, sys
p = json.load(open(sys.argv[1]))
p["layout"] = "volume"; del p["grid"]; del p["orientation"]
for i, b in enumerate(p["beads"]):
    b["z"] = 5.0 * (i % 3); b["anchor"] = i < 2
json.dump(p, open(sys.argv[2], "w"))
PY
if "$bin/carm-detect" "$tmp/sim" --phantom "$tmp/vol.json" --angles-from "$tmp/sim/dataset.json" \
     -o "$tmp/vol.det.json" 2>"$tmp/err"; then
  echo "FAIL: the plate's images labelled as a 3-D phantom"; exit 1
fi
grep -q "no usable 3-D phantom view" "$tmp/err" || { cat "$tmp/err"; echo "FAIL: no reason given"; exit 1; }
[ ! -e "$tmp/vol.det.json" ] || { echo "FAIL: output written on refusal"; exit 1; }
# --wire-mm means nothing for beads: a usage error, exit 2.
set +e
"$bin/carm-xray-sim" -o "$tmp/w" --board "$tmp/plate.json" --wire-mm 1 >/dev/null 2>&1
rc=$?
set -e
[ "$rc" = 2 ] || { echo "FAIL: --wire-mm with a bead file: exit $rc, expected 2"; exit 1; }
echo "PASS"
