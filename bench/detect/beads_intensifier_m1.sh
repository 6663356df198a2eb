#!/usr/bin/env bash
# Images -> M1 against truth for the bead phantoms behind the realistic intensifier
# (issue 12's last target): the marker sphere plate and the default 3-D bead phantom, each
# rendered with carm-xray-sim --intensifier-high-order and a dewarp-plate image per
# position, detected with the plate dewarp, fitted as M1; and, in the same run, without
# the dewarp (the baseline).
#   bash bench/detect/beads_intensifier_m1.sh BIN_DIR WORK_DIR [VIEWS]
# VIEWS: carm-xray-sim --views (default: the paper's 56).
set -euo pipefail
bin="$1"
work="$2"
views=${3:-}
rm -rf "$work"
mkdir -p "$work"
"$bin/carm-board" --plate marker --json "$work/plate.json" >/dev/null
"$bin/carm-board" --volume --json "$work/volume.json" >/dev/null
for phantom in plate volume; do
  sim="$work/$phantom"
  args=(-o "$sim" --board "$work/$phantom.json" --intensifier-high-order --plate-images)
  [ -n "$views" ] && args+=(--views "$views")
  start=$(date +%s)
  "$bin/carm-xray-sim" "${args[@]}" >/dev/null
  echo "== $phantom: rendered in $(( $(date +%s) - start )) s"
  for method in plate none; do
    extra=()
    [ $method = plate ] && extra=(--dewarp-plate "$sim/plate.json" --dewarp-images "$sim/plates")
    out="$sim/points_$method.json"
    "$bin/carm-detect" "$sim"/view_*.png --phantom "$work/$phantom.json" \
      --angles-from "$sim/dataset.json" "${extra[@]}" -o "$out" 2>&1 | tail -1 || true
    echo "-- $phantom, dewarp: $method"
    if [ -f "$out" ] && [ "$(grep -c '"alpha_deg"' "$out")" = "$(grep -c '"alpha_deg"' "$sim/dataset.json")" ]; then
      "$bin/carm-fit" "$out" -o "$sim/model_$method.carm" --model m1 --truth "$sim/truth.json" \
        --accept-poor-fit 2>/dev/null | grep -E "^(views|residual|truth)" || true
    else
      echo "M1 against truth: not run (views were left out; the truth file lists every view)"
    fi
  done
done
