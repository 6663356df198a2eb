#!/usr/bin/env bash
# Images of the wire board behind the realistic intensifier -> M1 against truth, with the
# dewarp plate, with the 5-term dewarp and with none, in one run (issue 12, item 3).
# 12 views (alpha -40, -15, 15, 40 x beta -20, 0, 20), 1024 x 1024, supersample 2.
#   bash bench/detect/plate_dewarp_m1.sh BIN_DIR WORK_DIR
set -euo pipefail
bin="$1"
work="$2"
rm -rf "$work"
views=-40:-20,-40:0,-40:20,-15:-20,-15:0,-15:20,15:-20,15:0,15:20,40:-20,40:0,40:20
start=$(date +%s)
"$bin/carm-xray-sim" -o "$work" --views "$views" --intensifier-high-order --plate-images \
  --supersample 2 | tail -1
echo "rendered in $(( $(date +%s) - start )) s"
for method in plate five none; do
  case $method in
    plate) extra=(--dewarp-plate "$work/plate.json" --dewarp-images "$work/plates") ;;
    five) extra=(--dewarp) ;;
    none) extra=() ;;
  esac
  echo "== $method"
  "$bin/carm-detect" "$work"/view_0*.png --angles-from "$work/dataset.json" "${extra[@]}" \
    -o "$work/points_$method.json" 2>&1 | grep -E "^plate|left out|refused" | sed 's/ \[tried.*//' || true
  # The truth file lists every rendered view: M1 against it only when none was left out.
  if [ "$(grep -c '"alpha_deg"' "$work/points_$method.json")" = 12 ]; then
    "$bin/carm-fit" "$work/points_$method.json" -o "$work/model_$method.carm" --model m1 \
      --truth "$work/truth.json" 2>/dev/null | grep -E "^(views|residual|truth)"
  else
    echo "M1 against truth: not run (views were left out, the truth file lists all 12)"
  fi
done
