#!/usr/bin/env bash
# Folders of console exports (issue 9, item 6): DICOM is told by content, so a Siemens
# `.IMA` file and a PACS file without an extension are read by carm-fit and carm-detect;
# the other files are skipped and named on one line, and a JPEG is never asked for DICOM
# tags. A PNG whose header declares 20000 x 20000 is refused from the header, by name.
set -euo pipefail
bin="$1"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
fail() { echo "FAIL: $*"; exit 1; }
"$bin/carm-xray-sim" -o "$tmp/sim" --dicom --views 0:0,20:-10,-20:15 --supersample 1 >/dev/null
mkdir "$tmp/in"
cp "$tmp/sim/view_000.dcm" "$tmp/in/IMG0001.IMA"
cp "$tmp/sim/view_001.dcm" "$tmp/in/IM00002"
cp "$tmp/sim/view_002.dcm" "$tmp/in/view.dcm"
cp "$tmp/sim/dataset.json" "$tmp/in/"
printf '\xff\xd8\xff\xe0\x00\x10JFIF\x00' > "$tmp/in/photo.jpg"
echo "alpha 20" > "$tmp/in/notes.txt"

check_folder_run() {  # $1 = tool, $2 = its stderr file
  for f in IMG0001.IMA IM00002 view.dcm; do
    grep -q "$f: [0-9]* points" "$2" "$tmp/$1.out" || fail "$1 did not read $f"; done
  grep -q "in: skipped 3 files: dataset.json, notes.txt (not an image" "$2" ||
    fail "$1 does not list the skipped files: $(cat "$2")"
  grep -q "photo.jpg (JPEG, not read" "$2" || fail "$1 does not say why photo.jpg is skipped"
  ! grep -q "(0018," "$2" || fail "$1 asked a skipped file for DICOM tags: $(cat "$2")"
}

"$bin/carm-fit" "$tmp/in" -o "$tmp/m.carm" --model m1 --no-baselines >"$tmp/carm-fit.out" 2>"$tmp/fit.err" ||
  fail "carm-fit on the folder: exit $? $(cat "$tmp/fit.err")"
check_folder_run carm-fit "$tmp/fit.err"
grep -q "\[3/3\]" "$tmp/fit.err" || fail "carm-fit did not detect 3 views"

"$bin/carm-detect" "$tmp/in" -o "$tmp/det.json" >"$tmp/carm-detect.out" 2>"$tmp/det.err" ||
  fail "carm-detect on the folder: exit $? $(cat "$tmp/det.err")"
check_folder_run carm-detect "$tmp/det.err"
[ "$(grep -c '"alpha_deg"' "$tmp/det.json")" = 3 ] || fail "carm-detect: expected 3 views"

# A folder with no image: the files are named, exit 1.
mkdir "$tmp/none"
cp "$tmp/in/photo.jpg" "$tmp/in/notes.txt" "$tmp/none/"
if "$bin/carm-fit" "$tmp/none" -o "$tmp/n.carm" 2>"$tmp/none.err"; then fail "carm-fit: no images accepted"; fi
grep -q "no image files" "$tmp/none.err" && grep -q "photo.jpg" "$tmp/none.err" ||
  fail "carm-fit, no images: $(cat "$tmp/none.err")"

# 20000 x 20000 (400 MB decoded, 390 kB on disk): refused from the header, by name.
python3 - "$tmp/huge.png" <<'PY'
import struct, sys, zlib
def chunk(t, d): return struct.pack(">I", len(d)) + t + d + struct.pack(">I", zlib.crc32(t + d))
w = h = 20000
z = zlib.compressobj(1)
idat = b"".join(z.compress(b"\0" * (w + 1)) for _ in range(h)) + z.flush()
open(sys.argv[1], "wb").write(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 0, 0, 0, 0))
                              + chunk(b"IDAT", idat) + chunk(b"IEND", b""))
PY
if "$bin/carm-detect" "$tmp/huge.png" --alpha 0 --beta 0 --sid 1000 -o "$tmp/h.json" 2>"$tmp/huge.err"; then
  fail "a 20000 x 20000 PNG was accepted"; fi
grep -q "huge.png: PNG IHDR width x height: 20000 x 20000 = 381.5 Mpx is above the limit of 64.0 Mpx" "$tmp/huge.err" ||
  fail "huge PNG: $(cat "$tmp/huge.err")"
[ ! -e "$tmp/h.json" ] || fail "a file was written"
echo "PASS"
