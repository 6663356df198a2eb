#!/usr/bin/env python3
"""Validate and dump a .carm blob (docs/blob-format.md, version 1.1), field by field.

A second decoder written from the spec alone (standard library only), so that a bug in
the C++ writer or the C runtime reader does not hide in both.

    carm_blob_dump.py FILE.carm [--json] [--eval ALPHA BETA SID]...

--json prints the model with the field names of the JSON twin (MODEL.json), plus the
section framing under "sections". --eval evaluates spec section 5 in pure Python (repeat it
for several queries); non-finite values are accepted as nan, inf, -inf. Each evaluation has
a status: 0 ok, 1 non-finite query, 2 SID not calibrated, 3 the result would overflow (a
finite but absurd query; the runtime's CARM_ERR_NONFINITE_RESULT), 4 a FLEX model's terms
make fx or fy <= 0 there (the runtime's CARM_ERR_BAD_POSE).
Exit status: 0 valid, 1 invalid (the message gives the byte offset and the field),
2 usage error or unreadable file.
"""
import json
import math
import struct
import sys
import zlib

MAGIC = b"\x89CARM\r\n\x1a"
KINDS = {1: "m1", 2: "m2", 3: "m3", 4: "dumay", 5: "per-view", 6: "flex"}
KNOWN = {"MODL": True, "KINE": True, "INTR": True, "PPOL": True, "DOMN": True,
         "VIEW": True, "META": False, "FLEX": True}  # tag -> critical bit
FLEX_CHANNELS = ("rot.x", "rot.y", "rot.z", "t.x", "t.y", "t.z", "focal", "aspect", "skew")
FLEX_BASES = {1: ("POLY", 6), 2: ("GRAVITY", 2)}  # basis_kind -> name, highest order
MAX_SECTIONS, MAX_VIEWS, MAX_DEGREE, MAX_STRING = 64, 1024, 6, 255
MAX_ANGLE = 360.0  # DOMN angles (limits and views), degrees
ROT_TOL = AXIS_TOL = 1e-9


class Invalid(Exception):
    def __init__(self, offset, field, why):
        super().__init__(f"byte {offset} ({field}): {why}")
        self.offset, self.field = offset, field


class Reader:
    """Little-endian fields at absolute offsets; bounds are proven by the framing checks."""

    def __init__(self, buf):
        self.buf = buf

    def u16(self, o):
        return struct.unpack_from("<H", self.buf, o)[0]

    def u32(self, o):
        return struct.unpack_from("<I", self.buf, o)[0]

    def i64(self, o):
        return struct.unpack_from("<q", self.buf, o)[0]

    def f64(self, o, field, positive=False):
        v = struct.unpack_from("<d", self.buf, o)[0]
        if not math.isfinite(v):
            raise Invalid(o, field, f"must be finite, is {v!r}")
        if positive and not v > 0:
            raise Invalid(o, field, f"must be > 0, is {v!r}")
        return v

    def angle(self, o, field):
        v = self.f64(o, field)
        if not abs(v) <= MAX_ANGLE:
            raise Invalid(o, field, f"must be within +-{MAX_ANGLE:g} degrees, is {v!r}")
        return v

    def f64s(self, o, n, field):
        return [self.f64(o + 8 * i, f"{field}[{i}]") for i in range(n)]

    def zero(self, o, field):
        if self.u32(o) != 0:
            raise Invalid(o, field, "reserved, must be 0")

    def rotation(self, o, field):
        R = self.f64s(o, 9, field)
        err = max(abs(sum(R[3 * k + i] * R[3 * k + j] for k in range(3)) - (i == j))
                  for i in range(3) for j in range(3))
        if err > ROT_TOL:
            raise Invalid(o, field, f"not orthonormal, max |R^T R - I| = {err:.3g}")
        if not det3(R) > 0:
            raise Invalid(o, field, "det <= 0 (a reflection)")
        return R


def flex_term_count(basis, order):
    return (order + 1) * (order + 2) // 2 if basis == 1 else (order + 1) ** 2


def det3(R):
    return (R[0] * (R[4] * R[8] - R[5] * R[7]) - R[1] * (R[3] * R[8] - R[5] * R[6])
            + R[2] * (R[3] * R[7] - R[4] * R[6]))


def decode(buf):
    """Section 4 in order. Returns the model as a dict (JSON-twin names) or raises Invalid."""
    n = len(buf)
    rd = Reader(buf)
    # 1. Header.
    if n < 32:
        raise Invalid(0, "file_size", f"a blob has at least 32 bytes, got {n}")
    if buf[:8] != MAGIC:
        raise Invalid(0, "magic", "not a carm blob")
    major, minor = rd.u16(8), rd.u16(10)
    if major != 1:
        raise Invalid(8, "version_major", f"is {major}; this decoder reads version 1")
    if rd.u32(12) != n:
        raise Invalid(12, "file_size", f"header says {rd.u32(12)} bytes, file has {n}")
    # 2. CRC, before any section is interpreted.
    if zlib.crc32(buf[:n - 4]) != rd.u32(n - 4):
        raise Invalid(n - 4, "crc32", "does not match the contents")
    # 3. Framing.
    count = rd.u32(16)
    if not 1 <= count <= MAX_SECTIONS:
        raise Invalid(16, "section_count", f"must be 1 .. 64, is {count}")
    rd.zero(20, "reserved")
    end, pos, secs, framing, raw_tags = n - 4, 24, {}, [], set()
    for i in range(count):
        if end - pos < 16:
            raise Invalid(pos, "section header", f"section {i} runs past the CRC")
        for j, c in enumerate(buf[pos:pos + 4]):
            if not 0x20 <= c <= 0x7e:
                raise Invalid(pos + j, "tag", f"byte {c} is not printable ASCII (0x20 .. 0x7E)")
        tag = buf[pos:pos + 4].decode("ascii")
        flags, size = rd.u32(pos + 4), rd.u32(pos + 8)
        if flags & ~1:
            raise Invalid(pos + 4, f"{tag}.flags", "reserved bits are set")
        rd.zero(pos + 12, f"{tag}.reserved")
        if size > end - pos - 16:
            raise Invalid(pos + 8, f"{tag}.payload_size", "runs past the CRC")
        if i == 0 and tag != "MODL":
            raise Invalid(pos, "tag", "the first section must be MODL")
        if buf[pos:pos + 4] in raw_tags:
            raise Invalid(pos, "tag", f"{tag} appears twice")
        raw_tags.add(buf[pos:pos + 4])
        critical = bool(flags & 1)
        if tag in KNOWN:
            if critical != KNOWN[tag]:
                raise Invalid(pos + 4, f"{tag}.flags", "wrong critical bit for a known section")
            secs[tag] = (pos, pos + 16, size)
        elif critical:
            raise Invalid(pos, "tag", f"unknown critical section {tag!r}")
        framing.append({"tag": tag, "offset": pos, "payload_size": size,
                        "critical": critical, "skipped": tag not in KNOWN})
        pos += 16 + size
    if pos != end:
        raise Invalid(pos, "section_count", "the sections do not fill the file up to the CRC")

    def payload(tag, want=None):
        hdr, o, size = secs[tag]
        if want is not None and size != want:
            raise Invalid(hdr + 8, f"{tag}.payload_size", f"is {size}, its counts imply {want}")
        return o, size

    # 4.-6. MODL, the kind's required sections, their values.
    o, _ = payload("MODL", 24)
    kind = rd.u32(o)
    if kind not in KINDS:
        raise Invalid(o, "MODL.model_kind", f"must be 1 .. 6, is {kind}")
    m = {"format": "carm-model-json", "blob_version": f"{major}.{minor}"}
    modl = m["MODL"] = {"model_kind": kind, "model_kind_name": KINDS[kind], "flags": rd.u32(o + 4),
                        "image_width": rd.u32(o + 8), "image_height": rd.u32(o + 12),
                        "pixel_pitch_mm": rd.f64(o + 16, "MODL.pixel_pitch_mm", True)}
    if modl["flags"] & ~7:
        raise Invalid(o + 4, "MODL.flags", "reserved bits are set")
    if (modl["flags"] & 6) == 6:  # 3.1: mirrored in u and v is a half turn, written as proper
        raise Invalid(o + 4, "MODL.flags", "mirrored in u and in v (a half turn) is not allowed")
    for off, name in ((8, "image_width"), (12, "image_height")):
        if not 1 <= modl[name] <= 65535:
            raise Invalid(o + off, f"MODL.{name}", "must be 1 .. 65535")
    chain, ppol, view, flex = kind != 5, kind in (2, 3, 4, 6), kind in (1, 5), kind == 6
    for tag, needed in (("KINE", chain), ("INTR", chain), ("PPOL", ppol), ("DOMN", True),
                        ("VIEW", view), ("FLEX", flex)):
        if needed and tag not in secs:
            raise Invalid(o, "MODL.model_kind", f"{KINDS[kind]} needs a {tag} section")
        if not needed and tag in secs:
            raise Invalid(secs[tag][0], "tag", f"{tag} is forbidden for {KINDS[kind]}")

    o, size = payload("DOMN")
    if size < 72:
        payload("DOMN", 72)
    nv = rd.u32(o + 64)
    if not 1 <= nv <= MAX_VIEWS:
        raise Invalid(o + 64, "DOMN.n_views", f"must be 1 .. 1024, is {nv}")
    payload("DOMN", 72 + 24 * nv)
    names = ("alpha_min_deg", "alpha_max_deg", "beta_min_deg", "beta_max_deg", "sid_min_mm",
             "sid_max_mm", "angle_tol_deg", "sid_tol_mm")
    d = m["DOMN"] = {k: (rd.angle if i < 4 else rd.f64)(o + 8 * i, "DOMN." + k)
                     for i, k in enumerate(names)}
    for lo, hi, off in (("alpha_min_deg", "alpha_max_deg", 0), ("beta_min_deg", "beta_max_deg", 16),
                        ("sid_min_mm", "sid_max_mm", 32)):
        if not d[lo] <= d[hi]:
            raise Invalid(o + off, "DOMN." + lo, f"must be <= {hi}")
    if not d["sid_min_mm"] > 0:
        raise Invalid(o + 32, "DOMN.sid_min_mm", "must be > 0")
    for k, off in (("angle_tol_deg", 48), ("sid_tol_mm", 56)):
        if not d[k] >= 0:
            raise Invalid(o + off, "DOMN." + k, "must be >= 0")
    rd.zero(o + 68, "DOMN.reserved")
    d["n_views"] = nv
    d["views"] = []
    for i in range(nv):
        v = o + 72 + 24 * i
        f = f"DOMN.views[{i}]"
        d["views"].append([rd.angle(v, f + ".alpha_deg"), rd.angle(v + 8, f + ".beta_deg"),
                           rd.f64(v + 16, f + ".sid_mm", True)])

    if chain:
        o, _ = payload("KINE", 224)
        k = m["KINE"] = {"E0_R": rd.rotation(o, "KINE.E0_R"), "E0_t": rd.f64s(o + 72, 3, "KINE.E0_t"),
                         "r": rd.f64(o + 96, "KINE.r", True), "a": rd.f64s(o + 104, 3, "KINE.a"),
                         "p": rd.f64s(o + 128, 3, "KINE.p"), "Eac_R": rd.rotation(o + 152, "KINE.Eac_R")}
        norm = math.sqrt(sum(x * x for x in k["a"]))
        if abs(norm - 1) > AXIS_TOL:
            raise Invalid(o + 104, "KINE.a", f"must be a unit vector, |a| = {norm!r}")
        o, _ = payload("INTR", 24)
        fk = rd.u32(o)
        rd.zero(o + 4, "INTR.reserved")
        if fk == 1 and kind != 3:
            m["INTR"] = {"focal_kind": 1, "focal_kind_name": "FIXED",
                         "f_px": rd.f64(o + 8, "INTR.f_px", True),
                         "sid_cal_mm": rd.f64(o + 16, "INTR.sid_cal_mm", True)}
        elif fk == 2 and kind in (3, 4, 6):
            m["INTR"] = {"focal_kind": 2, "focal_kind_name": "LINEAR_SID",
                         "k_px_per_mm": rd.f64(o + 8, "INTR.k_px_per_mm", True),
                         "delta_mm": rd.f64(o + 16, "INTR.delta_mm")}
            if not d["sid_min_mm"] + m["INTR"]["delta_mm"] > 0:
                raise Invalid(o + 16, "INTR.delta_mm", "sid + delta must be > 0 over the SID range")
        else:
            raise Invalid(o, "INTR.focal_kind", f"{fk} is not allowed for {KINDS[kind]}")

    if ppol:
        o, size = payload("PPOL")
        if size < 8:
            payload("PPOL", 40)
        du, dv = rd.u32(o), rd.u32(o + 4)
        for deg, off, name in ((du, 0, "deg_u"), (dv, 4, "deg_v")):
            if deg > MAX_DEGREE:
                raise Invalid(o + off, "PPOL." + name, f"must be 0 .. 6, is {deg}")
            if kind == 4 and deg != 0:
                raise Invalid(o + off, "PPOL." + name, "DUMAY must have degree 0")
        nu, nvv = (du + 1) * (du + 2) // 2, (dv + 1) * (dv + 2) // 2
        payload("PPOL", 40 + 8 * (nu + nvv))
        m["PPOL"] = {"deg_u": du, "deg_v": dv, "alpha_c": rd.f64(o + 8, "PPOL.alpha_c"),
                     "alpha_s": rd.f64(o + 16, "PPOL.alpha_s", True),
                     "beta_c": rd.f64(o + 24, "PPOL.beta_c"),
                     "beta_s": rd.f64(o + 32, "PPOL.beta_s", True),
                     "a_j": rd.f64s(o + 40, nu, "PPOL.a_j"),
                     "b_j": rd.f64s(o + 40 + 8 * nu, nvv, "PPOL.b_j")}

    if flex:  # 1.1, section 3.8: sizes and counts first, then the values in file order
        o, size = payload("FLEX")
        if size < 128:
            payload("FLEX", 128)
        basis, order = rd.u32(o), rd.u32(o + 4)
        if basis not in FLEX_BASES:
            raise Invalid(o, "FLEX.basis_kind", f"must be 1 (POLY) or 2 (GRAVITY), is {basis}")
        top = FLEX_BASES[basis][1]
        if order > top:
            raise Invalid(o + 4, "FLEX.order", f"must be 0 .. {top} for this basis, is {order}")
        n_terms = flex_term_count(basis, order)
        counts = [rd.u32(o + 88 + 4 * c) for c in range(9)]
        for c, n_c in enumerate(counts):
            if n_c > n_terms:
                raise Invalid(o + 88 + 4 * c, f"FLEX.n_coef[{FLEX_CHANNELS[c]}]",
                              f"is {n_c}; the basis has {n_terms} terms")
        rd.zero(o + 124, "FLEX.reserved")
        payload("FLEX", 128 + 8 * sum(counts))
        fx = m["FLEX"] = {"basis_kind": basis, "basis_kind_name": FLEX_BASES[basis][0],
                          "order": order, "alpha_c": rd.f64(o + 8, "FLEX.alpha_c"),
                          "alpha_s": rd.f64(o + 16, "FLEX.alpha_s", True),
                          "beta_c": rd.f64(o + 24, "FLEX.beta_c"),
                          "beta_s": rd.f64(o + 32, "FLEX.beta_s", True)}
        for off, name in ((40, "gravity_ref"), (64, "gravity_axis")):
            g = fx[name] = rd.f64s(o + off, 3, "FLEX." + name)
            norm = math.sqrt(sum(x * x for x in g))
            if abs(norm - 1) > AXIS_TOL:
                raise Invalid(o + off, "FLEX." + name, f"must be a unit vector, |g| = {norm!r}")
        fx["n_coef"] = dict(zip(FLEX_CHANNELS, counts))
        fx["coef"], c = {}, o + 128
        for name, n_c in zip(FLEX_CHANNELS, counts):
            fx["coef"][name] = rd.f64s(c, n_c, f"FLEX.coef[{name}]")
            c += 8 * n_c

    if view:
        o, size = payload("VIEW")
        if size < 8:
            payload("VIEW", 8)
        rows, cols = rd.u32(o), rd.u32(o + 4)
        if rows != nv:
            raise Invalid(o, "VIEW.n_rows", f"must equal DOMN n_views ({nv})")
        want = 2 if kind == 1 else 15
        if cols != want:
            raise Invalid(o + 4, "VIEW.n_cols", f"must be {want} for {KINDS[kind]}")
        payload("VIEW", 8 + 8 * rows * cols)
        table = []
        for i in range(rows):
            r, f = o + 8 + 8 * cols * i, f"VIEW.row[{i}]"
            if kind == 1:
                table.append({"u0": rd.f64(r, f + ".u0"), "v0": rd.f64(r + 8, f + ".v0")})
            else:
                table.append({"f": rd.f64(r, f + ".f", True), "u0": rd.f64(r + 8, f + ".u0"),
                              "v0": rd.f64(r + 16, f + ".v0"), "R": rd.rotation(r + 24, f + ".R"),
                              "t": rd.f64s(r + 96, 3, f + ".t")})
        m["VIEW"] = {"n_rows": rows, "n_cols": cols, "rows": table}

    if "META" in secs:
        o, size = payload("META")
        if size < 80:
            payload("META", 80)
        md = m["META"] = {"created_unix_s": rd.i64(o), "dataset_sha256": buf[o + 8:o + 40].hex(),
                          "rms_px": rd.f64(o + 40, "META.rms_px"),
                          "mean_px": rd.f64(o + 48, "META.mean_px"),
                          "max_px": rd.f64(o + 56, "META.max_px"), "n_points": rd.u32(o + 64),
                          "n_rejected": rd.u32(o + 68), "seed": rd.u32(o + 72)}
        rd.zero(o + 76, "META.reserved")
        s, meta_end = o + 80, o + size
        for name in ("device", "phantom", "fitter_version"):
            if meta_end - s < 2:
                raise Invalid(s, "META." + name, "string length runs past the section")
            ln = rd.u16(s)
            if ln > MAX_STRING:
                raise Invalid(s, "META." + name, f"is {ln} bytes; at most {MAX_STRING}")
            if meta_end - s - 2 < ln:
                raise Invalid(s, "META." + name, "string runs past the section")
            raw = buf[s + 2:s + 2 + ln]
            try:  # Python's strict codec refuses overlong forms, surrogates, > U+10FFFF
                md[name] = raw.decode("utf-8")
            except UnicodeDecodeError:
                md[name] = None
            if md[name] is None or 0 in raw:
                raise Invalid(s + 2, "META." + name, "not valid UTF-8 without NUL")
            s += 2 + ln
        if s != meta_end:
            raise Invalid(secs["META"][0] + 8, "META.payload_size", "must be 80 + the strings")
    m["sections"] = framing
    return m


# --- Section 5: evaluation, 3x3 matrices as row-major lists of 9 -----------------------

def matmul(A, B):
    return [sum(A[3 * i + k] * B[3 * k + j] for k in range(3)) for i in range(3) for j in range(3)]


def matvec(A, x):
    return [sum(A[3 * i + k] * x[k] for k in range(3)) for i in range(3)]


def transpose(A):
    return [A[3 * j + i] for i in range(3) for j in range(3)]


def compose(T1, T2):  # (R1, t1) * (R2, t2)
    return matmul(T1[0], T2[0]), [a + b for a, b in zip(matvec(T1[0], T2[1]), T1[1])]


def rodrigues(axis, angle):
    c, s = math.cos(angle), math.sin(angle)
    x, y, z = axis
    K = [0, -z, y, z, 0, -x, -y, x, 0]
    return [c * (i % 4 == 0) + s * K[i] + (1 - c) * axis[i // 3] * axis[i % 3] for i in range(9)]


def exp_so3(w):
    """Rotation of the rotation vector w: Rodrigues about w / |w| by |w| radians."""
    th = math.sqrt(sum(x * x for x in w))
    if th == 0:
        return [1.0, 0, 0, 0, 1.0, 0, 0, 0, 1.0]
    return rodrigues([x / th for x in w], th)


def flex_basis(fx, alpha, beta):
    """The basis terms of section 3.8 at (alpha, beta), in coefficient order."""
    order = fx["order"]
    if fx["basis_kind"] == 1:
        x = (alpha - fx["alpha_c"]) / fx["alpha_s"]
        y = (beta - fx["beta_c"]) / fx["beta_s"]
        terms = []
        for n in range(order + 1):
            for i in range(n + 1):
                p = 1.0
                for _ in range(n - i):
                    p *= x
                for _ in range(i):
                    p *= y
                terms.append(p)
        return terms
    # gravity into the source-motion frame: Rot(axis, alpha)^T, then Rx(beta)^T
    ga = matvec(transpose(rodrigues(fx["gravity_axis"], math.radians(alpha))), fx["gravity_ref"])
    c, s = math.cos(math.radians(beta)), math.sin(math.radians(beta))
    gx, gy, gz = ga[0], c * ga[1] + s * ga[2], -s * ga[1] + c * ga[2]
    return [1.0, gx, gy, gz, gx * gx, gy * gy, gx * gy, gx * gz, gy * gz][:(order + 1) ** 2]


def flex_values(fx, alpha, beta):
    b = flex_basis(fx, alpha, beta)
    v = [sum(cf * t for cf, t in zip(fx["coef"][name], b)) for name in FLEX_CHANNELS]
    return {"rot": v[0:3], "t": v[3:6], "focal": v[6], "aspect": v[7], "skew": v[8]}


def nearest_view(views, alpha, beta, sid=None, sid_tol=None):
    best, best_d2 = None, math.inf
    for j, (a, b, s) in enumerate(views):
        if sid is not None and abs(sid - s) > sid_tol:
            continue
        da, db = alpha - a, beta - b
        d2 = da * da + db * db  # inf on overflow, as in C (** would raise)
        if best is None or d2 < best_d2:  # strict: the lowest index wins a tie (inf too)
            best, best_d2 = j, d2
    return best, math.sqrt(best_d2)


def evaluate(m, alpha, beta, sid):
    """Returns {"status": 0 ok | 1 bad input | 2 SID not calibrated | 3 non-finite result,
    ...}. Status 3 is the runtime's CARM_ERR_NONFINITE_RESULT: a finite query so far from the
    model (or a model with such magnitudes) that some output overflows."""
    try:
        r = evaluate_unchecked(m, alpha, beta, sid)
    except (OverflowError, ValueError, ZeroDivisionError):  # no finite result
        return {"status": 3}
    if r["status"] == 0 and not all(math.isfinite(x) for key in RESULT_FIELDS for x in r[key]):
        return {"status": 3}
    return r


RESULT_FIELDS = ("K", "R", "t", "P", "source_w", "detector_centre_w")


def evaluate_unchecked(m, alpha, beta, sid):
    if not all(math.isfinite(x) for x in (alpha, beta, sid)):
        return {"status": 1}
    kind, d, flags = m["MODL"]["model_kind"], m["DOMN"], 0
    if kind == 5:
        j, dist = nearest_view(d["views"], alpha, beta, sid, d["sid_tol_mm"])
        if j is None:
            return {"status": 2}
        row = m["VIEW"]["rows"][j]
        f, u0, v0, R, t = row["f"], row["u0"], row["v0"], row["R"], row["t"]
        if dist > d["angle_tol_deg"]:
            flags |= 2
    else:
        k, rad = m["KINE"], math.pi / 180
        Ra = rodrigues(k["a"], alpha * rad)
        ealpha = (Ra, [p - q for p, q in zip(k["p"], matvec(Ra, k["p"]))])
        c, s = math.cos(beta * rad), math.sin(beta * rad)
        ebeta = ([1, 0, 0, 0, c, -s, 0, s, c], [0, k["r"] * s, k["r"] - k["r"] * c])
        T = compose(compose(compose((k["E0_R"], k["E0_t"]), ealpha), ebeta), (k["Eac_R"], [0, 0, 0]))
        if kind == 6:  # section 5.9: T_w_cam [Exp(rot) | t]
            fv = flex_values(m["FLEX"], alpha, beta)
            T = compose(T, (exp_so3(fv["rot"]), fv["t"]))
        R = transpose(T[0])
        t = [-x for x in matvec(R, T[1])]
        intr = m["INTR"]
        if intr["focal_kind"] == 1:
            if abs(sid - intr["sid_cal_mm"]) > d["sid_tol_mm"]:
                return {"status": 2}
            f = intr["f_px"]
        else:
            f = intr["k_px_per_mm"] * (sid + intr["delta_mm"])
            if not f > 0:  # sid <= -delta: section 5.3 makes it an error
                return {"status": 2}
        if kind == 1:
            j, dist = nearest_view(d["views"], alpha, beta)
            u0, v0 = m["VIEW"]["rows"][j]["u0"], m["VIEW"]["rows"][j]["v0"]
            if dist > d["angle_tol_deg"]:
                flags |= 2
        else:
            pp = m["PPOL"]
            x, y = (alpha - pp["alpha_c"]) / pp["alpha_s"], (beta - pp["beta_c"]) / pp["beta_s"]

            def power(b, e):  # by products: inf on overflow, where ** would raise
                p = 1.0
                for _ in range(e):
                    p *= b
                return p

            def poly(coef, deg):
                terms = [power(x, n - i) * power(y, i) for n in range(deg + 1) for i in range(n + 1)]
                return sum(cf * b for cf, b in zip(coef, terms))
            u0, v0 = poly(pp["a_j"], pp["deg_u"]), poly(pp["b_j"], pp["deg_v"])
    focal, aspect, skew = (fv["focal"], fv["aspect"], fv["skew"]) if kind == 6 else (0.0, 0.0, 0.0)
    fx = f * (1 + focal)
    fy = fx * (1 + aspect)
    if not (fx > 0 and fy > 0) and math.isfinite(fx) and math.isfinite(fy):
        return {"status": 4}
    K = [fx, skew, u0, 0.0, fy, v0, 0.0, 0.0, 1.0]
    KR, Kt = matmul(K, R), matvec(K, t)
    P = [KR[0], KR[1], KR[2], Kt[0], KR[3], KR[4], KR[5], Kt[1], KR[6], KR[7], KR[8], Kt[2]]
    Rt = transpose(R)
    source = [-x for x in matvec(Rt, t)]
    z = fx * m["MODL"]["pixel_pitch_mm"]
    uc, vc = 0.5 * (m["MODL"]["image_width"] - 1), 0.5 * (m["MODL"]["image_height"] - 1)
    yn = (vc - v0) / fy
    centre_cam = [(uc - u0 - skew * yn) / fx * z, yn * z, z]  # K^-1 (uc, vc, 1) at depth z
    detector = matvec(Rt, [p - q for p, q in zip(centre_cam, t)])
    # 5.10: a mirrored read-out maps through the flip F: row 0 (1) of K and P becomes
    # (W - 1) (H - 1) times row 2 minus itself
    mirror = m["MODL"]["flags"] & 6
    if mirror:
        row, n = (0, 2 * uc) if mirror == 2 else (1, 2 * vc)
        for M, w in ((K, 3), (P, 4)):
            M[row * w:(row + 1) * w] = [n * b - a for a, b in zip(M[row * w:(row + 1) * w], M[2 * w:3 * w])]
    if not (d["alpha_min_deg"] <= alpha <= d["alpha_max_deg"]
            and d["beta_min_deg"] <= beta <= d["beta_max_deg"]
            and d["sid_min_mm"] <= sid <= d["sid_max_mm"]):
        flags |= 1
    return {"status": 0, "flags": flags, "K": K, "R": R, "t": t, "P": P, "source_w": source,
            "detector_centre_w": detector}


# --- Output ---------------------------------------------------------------------------

def print_human(m):
    print(f"carm blob version {m['blob_version']}, valid")
    for s in m["sections"]:
        kind = "critical" if s["critical"] else "non-critical"
        skipped = ", skipped (unknown)" if s["skipped"] else ""
        print(f"section {s['tag']} at byte {s['offset']}: {s['payload_size']} bytes, {kind}{skipped}")
    for tag in ("MODL", "KINE", "INTR", "PPOL", "DOMN", "FLEX", "VIEW", "META"):
        if tag in m:
            print(f"{tag}:")
            for key, value in m[tag].items():
                if isinstance(value, list) and value and isinstance(value[0], (list, dict)):
                    print(f"  {key}:")
                    for i, row in enumerate(value):
                        print(f"    [{i}] {row}")
                else:
                    print(f"  {key} = {value}")


def finite_or_text(x):
    return x if math.isfinite(x) else repr(x)


def main(argv):
    usage = "usage: carm_blob_dump.py FILE.carm [--json] [--eval ALPHA BETA SID]..."
    path, as_json, queries, i = None, False, [], 0
    while i < len(argv):
        a = argv[i]
        if a == "--json":
            as_json = True
        elif a == "--eval":
            try:
                queries.append(tuple(float(x) for x in argv[i + 1:i + 4]))
                assert len(queries[-1]) == 3
            except (ValueError, AssertionError):
                print(f"carm_blob_dump.py: --eval needs three numbers ALPHA BETA SID\n{usage}",
                      file=sys.stderr)
                return 2
            i += 3
        elif a in ("-h", "--help"):
            print(__doc__)
            return 0
        elif path is None and not a.startswith("--"):
            path = a
        else:
            print(f"carm_blob_dump.py: unexpected argument {a!r}\n{usage}", file=sys.stderr)
            return 2
        i += 1
    if path is None:
        print(usage, file=sys.stderr)
        return 2
    try:
        with open(path, "rb") as fh:
            buf = fh.read()
    except OSError as e:
        print(f"carm_blob_dump.py: cannot read {path}: {e.strerror}", file=sys.stderr)
        return 2
    try:
        m = decode(buf)
    except Invalid as e:
        print(f"{path}: invalid carm blob: {e}", file=sys.stderr)
        return 1
    results = []
    for a, b, s in queries:
        r = evaluate(m, a, b, s)
        results.append({"query": [finite_or_text(a), finite_or_text(b), finite_or_text(s)], **r})
    if as_json:
        out = dict(m, evaluations=results) if queries else m
        print(json.dumps(out, indent=1))
    else:
        print_human(m)
        for r in results:
            fields = ", ".join(f"{k} = {v}" for k, v in r.items() if k != "query")
            print(f"eval {r['query']}: {fields}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
