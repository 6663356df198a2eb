#!/usr/bin/env bash
# --jobs (issue 14): the images detected on 1 and on 4 threads give the same dataset bytes,
# the same warnings and progress lines in the same order, and the same first error; carm-fit
# on 1 thread and on the default (one per core) writes the same model (the JSON twin
# without its creation time) and the same baseline figures. Bad counts are usage errors
# naming --jobs.
set -euo pipefail
bin="$1"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
fail() { echo "FAIL: $*"; exit 1; }
# DICOM, so the angles come from the tags; one view at 1 quantum per pixel is refused.
"$bin/carm-xray-sim" -o "$tmp/sim" --dicom --supersample 1 \
  --views 0:0,20:-10,-20:15,35:5,-35:-5,10:25,-10:-25,50:0 >/dev/null
"$bin/carm-xray-sim" -o "$tmp/shut" --dicom --supersample 1 --views 5:5 --photons 1 >/dev/null
mkdir "$tmp/in"
cp "$tmp"/sim/view_*.dcm "$tmp/in/"
cp "$tmp/shut/view_000.dcm" "$tmp/in/view_003b.dcm"  # in the middle of the order

for j in 1 4; do  # the same output name in two folders: the lines name it
  mkdir "$tmp/o$j"
  "$bin/carm-detect" "$tmp/in" -o "$tmp/o$j/det.json" --jobs "$j" >"$tmp/det$j.out" 2>"$tmp/det$j.err" ||
    fail "carm-detect --jobs $j: exit $? $(cat "$tmp/det$j.err")"
done
mkdir "$tmp/od"  # the dataset names its images relative to its own folder
"$bin/carm-detect" "$tmp/in" -o "$tmp/od/det.json" >/dev/null 2>"$tmp/detdef.err" ||
  fail "carm-detect without --jobs: exit $? $(cat "$tmp/detdef.err")"
cmp "$tmp/o1/det.json" "$tmp/o4/det.json" || fail "--jobs 1 and --jobs 4 datasets differ"
cmp "$tmp/o1/det.json" "$tmp/od/det.json" || fail "--jobs 1 and the default datasets differ"
# carm-detect prints the progress lines on stdout, the warnings on stderr.
same_lines() { diff <(sed 's|/o[14]/|/oN/|' "$1") <(sed 's|/o[14]/|/oN/|' "$2"); }
same_lines "$tmp/det1.out" "$tmp/det4.out" || fail "--jobs 1 and --jobs 4 print different lines"
same_lines "$tmp/det1.err" "$tmp/det4.err" || fail "--jobs 1 and --jobs 4 warn differently"
grep -q "1 left out" "$tmp/det4.out" || fail "the dataset does not count the refused view"
grep -q "view_003b.dcm: no usable board" "$tmp/det4.out" || fail "the dark view is not refused: $(cat "$tmp/det4.out")"
[ "$(grep -c '"alpha_deg"' "$tmp/o4/det.json")" = 8 ] || fail "expected 8 views in the dataset"
# The progress lines in file order: [1/9] .. [9/9].
[ "$(grep -o '^\[[0-9]*/9\]' "$tmp/det4.out" | tr -dc '0-9/\n' | cut -d/ -f1 | tr '\n' ' ')" = \
  "1 2 3 4 5 6 7 8 9 " ] || fail "progress lines out of order: $(cat "$tmp/det4.out")"

# The first bad file (in file order) is the one named, whatever the thread count.
mkdir "$tmp/bad"
cp "$tmp"/sim/view_*.dcm "$tmp/bad/"
head -c 3000 "$tmp/sim/view_001.dcm" > "$tmp/bad/view_001.dcm"
head -c 3000 "$tmp/sim/view_005.dcm" > "$tmp/bad/view_005.dcm"
for j in 1 4; do
  set +e
  "$bin/carm-detect" "$tmp/bad" -o "$tmp/o$j/bad.json" --jobs "$j" >/dev/null 2>"$tmp/bad$j.err"
  rc=$?
  set -e
  [ "$rc" = 1 ] || fail "a truncated file with --jobs $j: exit $rc, expected 1"
  [ ! -e "$tmp/o$j/bad.json" ] || fail "--jobs $j wrote a dataset despite the error"
done
same_lines "$tmp/bad1.err" "$tmp/bad4.err" || fail "the error differs between --jobs 1 and 4"
grep -q "view_001.dcm" "$tmp/bad4.err" || fail "the error does not name the first bad file: $(cat "$tmp/bad4.err")"

# Bad counts: usage errors naming --jobs, for every tool that shares the option.
for v in 0 -1 257 2.5 x ""; do
  for tool in carm-detect carm-fit; do
    set +e
    "$bin/$tool" "$tmp/in" -o "$tmp/never.json" --jobs "$v" >/dev/null 2>"$tmp/usage.err"
    rc=$?
    set -e
    [ "$rc" = 2 ] || fail "$tool --jobs '$v': exit $rc, expected 2"
    grep -q -- "--jobs" "$tmp/usage.err" || fail "$tool --jobs '$v' does not name --jobs: $(cat "$tmp/usage.err")"
  done
done

# carm-fit from the images: the model and the baselines on 1 thread and on the default.
for j in 1 def; do
  jobs=(); [ "$j" = 1 ] && jobs=(--jobs 1)
  "$bin/carm-fit" "$tmp/in" -o "$tmp/m$j.carm" --model m1 --report "$tmp/r$j.json" "${jobs[@]}" \
    >/dev/null 2>"$tmp/fit$j.err" || fail "carm-fit ${jobs[*]}: exit $? $(cat "$tmp/fit$j.err")"
done
grep -v '"created_unix_s"' "$tmp/m1.json" > "$tmp/m1.twin"
grep -v '"created_unix_s"' "$tmp/mdef.json" > "$tmp/mdef.twin"
[ "$(wc -l < "$tmp/m1.twin")" -gt 20 ] || fail "the JSON twin is nearly empty"
cmp "$tmp/m1.twin" "$tmp/mdef.twin" || fail "carm-fit --jobs 1 and the default wrote different models"
# The baselines' figures, all but their times.
figures() { grep -A8 "\"$2\"" "$1" | grep -E '"(ran|rms_px|mean_px|max_px|n_points|n_params)"'; }
for b in dumay per_view; do
  [ "$(figures "$tmp/r1.json" $b | wc -l)" = 6 ] || fail "no $b baseline figures in the report"
  diff <(figures "$tmp/r1.json" $b) <(figures "$tmp/rdef.json" $b) ||
    fail "the $b baseline differs between --jobs 1 and the default"
done
echo "PASS"
