#!/usr/bin/env bash
# Issue 11 through the command lines: an inverted PNG is labelled with no option, carm-fit
# takes the same detection options as carm-detect, --angles-from takes an image-only
# dataset, and when every image is refused both tools say why (the most common refusal and
# what to try) instead of "no motion views".
set -euo pipefail
bin="$1"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
"$bin/carm-xray-sim" -o "$tmp/inv" --views 0:0,20:-10 --supersample 1 --invert >/dev/null
# Inverted polarity, no --wires-bright: labelled, and the points match the truth's ids.
"$bin/carm-detect" "$tmp/inv" --angles-from "$tmp/inv/dataset.json" -o "$tmp/inv.json" >/dev/null
[ "$(grep -c '"alpha_deg"' "$tmp/inv.json")" = 2 ] || { echo "FAIL: inverted views not labelled"; exit 1; }
# Forcing the wrong polarity refuses every view, and the summary says to drop the flag.
if "$bin/carm-detect" "$tmp/inv" --angles-from "$tmp/inv/dataset.json" --wires-dark \
     -o "$tmp/x.json" >/dev/null 2>"$tmp/err"; then
  echo "FAIL: --wires-dark on bright wires gave a dataset"; exit 1
fi
grep -q 'no view had a usable board: 2 views refused, most often' "$tmp/err" ||
  { echo "FAIL: no summary"; cat "$tmp/err"; exit 1; }
grep -q 'drop --wires-dark' "$tmp/err" || { echo "FAIL: no polarity advice"; cat "$tmp/err"; exit 1; }
# An image-only dataset (views name an image, carry angles, no points) for --angles-from.
python3 - "$tmp/inv/dataset.json" "$tmp/inv/images.json" <<'PY'
import json, sys
d = json.load(open(sys.argv[1]))
for v in d["views"]:
    v.pop("points")
json.dump({"format": d["format"], "version": d["version"], "views": d["views"]}, open(sys.argv[2], "w"))
PY
"$bin/carm-detect" "$tmp/inv" --angles-from "$tmp/inv/images.json" -o "$tmp/inv2.json" >/dev/null
grep -q '"alpha_deg": 20' "$tmp/inv2.json" || { echo "FAIL: image-only --angles-from"; exit 1; }
# carm-fit: the same options are accepted and range-checked (exit 2 names the option).
set +e
"$bin/carm-fit" "$tmp/inv/images.json" -o "$tmp/m.carm" --wire-width 0 >/dev/null 2>"$tmp/err"
rc=$?
set -e
[ "$rc" = 2 ] && grep -q -- "--wire-width" "$tmp/err" || { echo "FAIL: carm-fit --wire-width 0: $rc"; cat "$tmp/err"; exit 1; }
# Every image refused: carm-fit says why, not "no motion views"; nothing written.
set +e
"$bin/carm-fit" "$tmp/inv/images.json" -o "$tmp/m.carm" --wires-dark -q >/dev/null 2>"$tmp/err"
rc=$?
set -e
[ "$rc" = 1 ] || { echo "FAIL: carm-fit exit $rc"; cat "$tmp/err"; exit 1; }
grep -q 'no view had a usable board' "$tmp/err" || { echo "FAIL: carm-fit summary"; cat "$tmp/err"; exit 1; }
! grep -q 'no motion views' "$tmp/err" || { echo "FAIL: misleading message"; cat "$tmp/err"; exit 1; }
[ ! -e "$tmp/m.carm" ] || { echo "FAIL: a model was written"; exit 1; }
echo "PASS"
