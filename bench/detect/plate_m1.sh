#!/usr/bin/env bash
# Images -> M1 with the marker sphere plate on a flat panel: render the paper's 56 views,
# detect (angles from the renderer's dataset: PNGs carry none), fit M1, error vs truth.
#   bench/detect/plate_m1.sh BIN_DIR WORK_DIR
set -euo pipefail
bin="$1"
work="$2"
rm -rf "$work"
mkdir -p "$work"
"$bin/carm-board" --plate marker --json "$work/plate.json" >/dev/null
"$bin/carm-xray-sim" -o "$work/sim" --board "$work/plate.json" >/dev/null
"$bin/carm-detect" "$work/sim" --phantom "$work/plate.json" --angles-from "$work/sim/dataset.json" \
  -o "$work/detected.json" 2>&1 | tail -1
"$bin/carm-fit" "$work/detected.json" -o "$work/model.carm" --model m1 --truth "$work/sim/truth.json" \
  2>/dev/null | grep -E "^(model|views|residual|truth|per-view)"
