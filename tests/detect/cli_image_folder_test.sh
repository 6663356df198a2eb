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

# The read-out declared on carm-fit's image input (images without a flip tag: no note about
# tags) reaches the model: MODL flag bit 1, and carm_eval's P is F P of a proper camera, so
# on the board's plane it projects like the proper fit of the same images (a planar board
# cannot tell the two apart; docs/usage.md, "Mirrored read-outs").
"$bin/carm-fit" "$tmp/in" -o "$tmp/mu.carm" --model m1 --no-baselines --readout mirrored-u \
  >"$tmp/mu.out" 2>"$tmp/mu.err" || fail "carm-fit --readout mirrored-u: exit $? $(cat "$tmp/mu.err")"
grep -q "read-out declared mirrored-u" "$tmp/mu.out" || fail "carm-fit did not note the read-out"
! grep -q "overrides the images' tags" "$tmp/mu.err" || fail "a note about tags the images do not have"
"$bin/carm-query" "$tmp/m.carm" --alpha 20 --beta -10 --sid 1000 >"$tmp/qp.json"
"$bin/carm-query" "$tmp/mu.carm" --alpha 20 --beta -10 --sid 1000 >"$tmp/qu.json"
python3 - "$tmp/mu.json" "$tmp/qp.json" "$tmp/qu.json" <<'PY' || fail "the mirrored-u model"
import json, sys
flags = json.load(open(sys.argv[1]))["MODL"]["flags"]
assert flags == 2, f"MODL flags {flags}, expected 2 (bit 1: mirrored in u)"
Pp, Pu = (json.loads(open(f).readline())["P"] for f in sys.argv[2:4])
Ku = json.loads(open(sys.argv[3]).readline())["K"]
assert Ku[0][0] < 0, f"K[0][0] = {Ku[0][0]}: a mirrored-u camera has fx < 0"
def px(P, X):
    h = [sum(P[r][c] * X[c] for c in range(3)) + P[r][3] for r in range(3)]
    return h[0] / h[2], h[1] / h[2]
worst = 0
for X in [(x, y, 0.0) for x in (-60, 0, 60) for y in (-60, 0, 60)]:  # on the board's plane
    (a, b), (c, d) = px(Pp, X), px(Pu, X)
    worst = max(worst, abs(a - c), abs(b - d))
assert worst < 0.5, f"on the board's plane the two fits differ by {worst:.3f} px"
PY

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
