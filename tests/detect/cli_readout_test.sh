#!/usr/bin/env bash
# carm-detect and carm-fit's image input declare the detector read-out (docs/usage.md,
# "Mirrored read-outs"): --readout, else the DICOM tags (0018,7034) / (0018,7032), written
# into the dataset as image.readout. A view rendered by carm-xray-sim and flipped left-right
# (the read-out of a mirrored detector) is detected, and its points are the flipped
# rendering's: u' = W - 1 - u of the unflipped view's, against the renderer's own points.
set -euo pipefail
bin="$1"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
"$bin/carm-xray-sim" -o "$tmp/sim" --views 0:0,20:-10 --supersample 1 >/dev/null
"$bin/carm-xray-sim" -o "$tmp/dcm" --views 0:0,20:-10 --supersample 1 --dicom >/dev/null
geo=(--angles-from "$tmp/sim/dataset.json")

# --readout, and a bad value refused as a usage error (exit 2) naming the three values.
"$bin/carm-detect" "$tmp/sim" "${geo[@]}" --readout mirrored-v -o "$tmp/v.json" >/dev/null
grep -q '"readout": "mirrored-v"' "$tmp/v.json" || { echo "FAIL: --readout not written"; exit 1; }
"$bin/carm-detect" "$tmp/sim" "${geo[@]}" -o "$tmp/p.json" >/dev/null
! grep -q '"readout"' "$tmp/p.json" || { echo "FAIL: a proper dataset names a read-out"; exit 1; }
set +e
"$bin/carm-detect" "$tmp/sim" "${geo[@]}" --readout flipped -o "$tmp/x.json" 2>"$tmp/err" >/dev/null
rc=$?
set -e
[ "$rc" = 2 ] || { echo "FAIL: bad --readout exit $rc, expected 2"; exit 1; }
grep -q 'expected proper, mirrored-u or mirrored-v, got "flipped"' "$tmp/err" || {
  echo "FAIL: bad --readout message"; cat "$tmp/err"; exit 1; }

# The DICOM tags: (0018,7034) YES in both files = mirrored-u; in one only = refused.
tag() {  # FILE FLIP [ROTATION]: insert the Field of View tags into an explicit-VR LE file
  python3 - "$@" <<'PY'
import struct, sys
path, flip = sys.argv[1], sys.argv[2]
rot = sys.argv[3] if len(sys.argv) > 3 else None
b = bytearray(open(path, "rb").read())
pos = 132  # after the preamble and "DICM"
long_vr = {b"OB", b"OW", b"OF", b"SQ", b"UT", b"UN", b"OD", b"OL", b"UC", b"UR", b"OV"}
def elem(tag, vr, value):
    value += b" " * (len(value) % 2)
    return struct.pack("<HH", *tag) + vr + struct.pack("<H", len(value)) + value
new = []
if rot is not None:
    new.append(((0x0018, 0x7032), elem((0x0018, 0x7032), b"DS", rot.encode())))
new.append(((0x0018, 0x7034), elem((0x0018, 0x7034), b"CS", flip.encode())))
while pos < len(b):
    g, e = struct.unpack_from("<HH", b, pos)
    vr = bytes(b[pos + 4:pos + 6])
    if g != 0x0002 and new and (g, e) > new[0][0]:
        b[pos:pos] = new[0][1]
        pos += len(new.pop(0)[1])
        continue
    if vr in long_vr:
        n = struct.unpack_from("<I", b, pos + 8)[0]
        pos += 12 + n
    else:
        n = struct.unpack_from("<H", b, pos + 6)[0]
        pos += 8 + n
open(path, "wb").write(b)
PY
}
mkdir -p "$tmp/u" "$tmp/mixed" "$tmp/rot"
cp "$tmp/dcm"/view_*.dcm "$tmp/u/"; cp "$tmp/dcm"/view_*.dcm "$tmp/mixed/"; cp "$tmp/dcm"/view_*.dcm "$tmp/rot/"
for f in "$tmp/u"/view_*.dcm; do tag "$f" YES 180; done
tag "$tmp/mixed/view_001.dcm" YES
tag "$tmp/rot/view_000.dcm" NO 90
geo_d=(--angles-from "$tmp/dcm/dataset.json")
"$bin/carm-detect" "$tmp/u" "${geo_d[@]}" -o "$tmp/u.json" >/dev/null
grep -q '"readout": "mirrored-u"' "$tmp/u.json" || { echo "FAIL: the flip tag was not read"; exit 1; }
"$bin/carm-detect" "$tmp/u" "${geo_d[@]}" --readout proper -o "$tmp/up.json" 2>"$tmp/err" >/dev/null
! grep -q '"readout"' "$tmp/up.json" || { echo "FAIL: --readout proper did not beat the tag"; exit 1; }
grep -q -- "--readout proper overrides the images' tags, which say: mirrored-u in 2" "$tmp/err" || {
  echo "FAIL: no note that the option beat the tags"; cat "$tmp/err"; exit 1; }
for case in mixed rot; do
  if "$bin/carm-detect" "$tmp/$case" "${geo_d[@]}" -o "$tmp/$case.json" 2>"$tmp/err" >/dev/null; then
    echo "FAIL: $case accepted"; exit 1
  fi
  [ ! -e "$tmp/$case.json" ] || { echo "FAIL: $case wrote a dataset"; exit 1; }
done
if "$bin/carm-detect" "$tmp/mixed" "${geo_d[@]}" -o "$tmp/m.json" 2>"$tmp/err" >/dev/null; then exit 1; fi
grep -q "disagree on the detector read-out: proper in 1 (first $tmp/mixed/view_000.dcm (no flip tag)); mirrored-u in 1 (first $tmp/mixed/view_001.dcm ((0018,7034) FieldOfViewHorizontalFlip YES))" "$tmp/err" || {
  echo "FAIL: disagreement message"; cat "$tmp/err"; exit 1; }
if "$bin/carm-detect" "$tmp/rot" "${geo_d[@]}" -o "$tmp/r.json" 2>"$tmp/err" >/dev/null; then exit 1; fi
grep -q "view_000.dcm: (0018,7032) FieldOfViewRotation: \"90\" deg" "$tmp/err" || {
  echo "FAIL: quarter-turn message"; cat "$tmp/err"; exit 1; }

# A view flipped left-right, declared: its points are the unflipped view's, mirrored.
python3 - "$tmp/sim/view_000.png" "$tmp/flip.png" <<'PY'
import struct, sys, zlib
# a 16-bit grey PNG, rows reversed left-right, written back (no libraries needed)
src, dst = sys.argv[1], sys.argv[2]
data = open(src, "rb").read()
pos, chunks = 8, []
while pos < len(data):
    n, = struct.unpack(">I", data[pos:pos + 4]); kind = data[pos + 4:pos + 8]
    chunks.append((kind, data[pos + 8:pos + 8 + n])); pos += 12 + n
ihdr = dict(chunks)[b"IHDR"]
w, h, depth, colour = struct.unpack(">IIBB", ihdr[:10])
assert colour == 0 and depth in (8, 16), (depth, colour)
bpp = depth // 8
raw = zlib.decompress(b"".join(c for k, c in chunks if k == b"IDAT"))
stride = w * bpp
rows, prev, i = [], bytearray(stride), 0
for _ in range(h):
    f = raw[i]; line = bytearray(raw[i + 1:i + 1 + stride]); i += 1 + stride
    for x in range(stride):
        a = line[x - bpp] if x >= bpp else 0; b = prev[x]; c = prev[x - bpp] if x >= bpp else 0
        if f == 1: line[x] = (line[x] + a) & 255
        elif f == 2: line[x] = (line[x] + b) & 255
        elif f == 3: line[x] = (line[x] + (a + b) // 2) & 255
        elif f == 4:
            p = a + b - c; pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
            line[x] = (line[x] + (a if pa <= pb and pa <= pc else b if pb <= pc else c)) & 255
    rows.append(bytes(line)); prev = line
out = b"".join(b"\0" + b"".join(r[k * bpp:(k + 1) * bpp] for k in range(w - 1, -1, -1)) for r in rows)
def chunk(kind, body):
    return struct.pack(">I", len(body)) + kind + body + struct.pack(">I", zlib.crc32(kind + body) & 0xffffffff)
open(dst, "wb").write(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", zlib.compress(out)) + chunk(b"IEND", b""))
PY
"$bin/carm-detect" "$tmp/flip.png" --alpha 0 --beta 0 --sid 1000 --readout mirrored-u -o "$tmp/f.json" >/dev/null
python3 - "$tmp/f.json" "$tmp/sim/dataset.json" <<'PY'
import json, sys
f, truth = (json.load(open(p)) for p in sys.argv[1:3])
W = truth["image"]["width"]
mine = {i: (u, v) for i, u, v in f["views"][0]["points"]}
true = {i: (W - 1 - u, v) for i, u, v in truth["views"][0]["points"]}  # the renderer's, flipped
common = sorted(set(mine) & set(true))
if f["image"].get("readout") != "mirrored-u" or len(common) < 100:
    sys.exit("FAIL: %r, %d common points" % (f["image"], len(common)))
err = sum(((mine[i][0] - true[i][0]) ** 2 + (mine[i][1] - true[i][1]) ** 2) ** 0.5 for i in common) / len(common)
print("flipped view: %d points, mean distance to the renderer's flipped points %.3f px" % (len(common), err))
if err > 0.5:
    sys.exit("FAIL: the flipped view's points are not the renderer's, mirrored")
PY
echo ok
