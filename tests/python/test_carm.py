"""Tests of the Python package `carm` against truth it does not produce: carm-query's output
on the golden blobs (tests/golden/v1.0), carm-query's verdict on corrupted blobs, NumPy
arithmetic with the returned P, and OpenGL's viewport formula written out here.

Environment (CTest sets both; tests/python/CMakeLists.txt):
  CARM_QUERY       the carm-query executable (tests that need it skip without it)
  CARM_GOLDEN_DIR  tests/golden/v1.0
"""
import json
import math
import os
import pathlib
import subprocess
import zlib

import numpy as np
import pytest

try:
    import carm
except ImportError as e:  # the package is installed by tools/setup, not by the build
    pytest.skip(f"carm package not installed in this Python ({e}): run tools/setup",
                allow_module_level=True)

GOLDEN = pathlib.Path(os.environ.get(
    "CARM_GOLDEN_DIR", pathlib.Path(__file__).resolve().parents[1] / "golden" / "v1.0"))
QUERY = os.environ.get("CARM_QUERY")
BLOBS = sorted(GOLDEN.glob("*.carm"))
TOL = 1e-12  # the brief's bound; carm-query prints %.17g, so equality is expected

needs_query = pytest.mark.skipif(not QUERY or not os.path.exists(QUERY),
                                 reason="CARM_QUERY (the carm-query executable) not set")


FLEX_BLOBS = sorted((GOLDEN.parent / "v1.1").glob("flex_*.carm"))


@needs_query
@pytest.mark.parametrize("blob", FLEX_BLOBS, ids=lambda p: p.stem)
def test_flex_blobs_kind_and_full_intrinsics_match_carm_query(blob):
    # Blob 1.1's flex kind: K carries the aspect and skew terms, as the C runtime returns them.
    try:
        model = carm.Model(blob)
    except carm.LoadError as e:  # an extension built before blob 1.1
        # Not this package's fault but the environment's: say so, do not fail the suite.
        pytest.skip(f"{e}: the installed carm package predates blob 1.1; rerun tools/setup "
                    "to test the flex blobs")
    assert model.info()["kind_name"] == "flex"
    rows = readouts(model)
    expected = run_query(blob, rows)
    non_square = 0
    for want, (a, b, s) in zip(expected, rows):
        if want["status"] != "ok":
            continue
        pose = model.eval(a, b, s)
        assert close(pose.K, want["K"]) and close(pose.P, want["P"]), (a, b, s)
        non_square += abs(pose.K[1, 1] / pose.K[0, 0] - 1) > 1e-9 or abs(pose.K[0, 1]) > 1e-9
    assert non_square > 0, "no read-out shows the flex model's aspect or skew"


def test_golden_blobs_present():
    assert FLEX_BLOBS, f"flex golden blobs missing in {GOLDEN.parent / 'v1.1'}"
    assert len(BLOBS) == 5, f"golden blobs missing in {GOLDEN}"


def readouts(model):
    """A grid over the calibrated domain, 20 % beyond it, a NaN and an absurd SID."""
    i = model.info()
    (a0, a1), (b0, b1), (s0, s1) = i["alpha_range_deg"], i["beta_range_deg"], i["sid_range_mm"]
    grid = [(a, b, s)
            for a in np.linspace(a0 - 0.2 * (a1 - a0), a1 + 0.2 * (a1 - a0), 7)
            for b in np.linspace(b0 - 0.2 * (b1 - b0), b1 + 0.2 * (b1 - b0), 5)
            for s in sorted({s0, 0.5 * (s0 + s1), s1})]
    grid += [(0.0, float("nan"), s0), (0.0, 0.0, 5 * s1 + 1000)]
    return np.array(grid)


def run_query(blob, rows):
    text = "".join(f"{a!r} {b!r} {s!r}\n" for a, b, s in rows.tolist())
    r = subprocess.run([QUERY, str(blob)], input=text, capture_output=True, text=True)
    assert r.returncode in (0, 1), r.stderr
    return [json.loads(line) for line in r.stdout.splitlines() if line.strip()]


def flag_names(flags):
    return [n for bit, n in ((carm.FLAG_OUTSIDE_DOMAIN, "outside_domain"),
                             (carm.FLAG_NOT_CALIBRATED_VIEW, "not_calibrated_view")) if flags & bit]


def close(x, y):
    x, y = np.asarray(x, float), np.asarray(y, float)
    return np.all(np.abs(x - y) <= TOL * np.maximum(1.0, np.abs(y)))


@needs_query
@pytest.mark.parametrize("blob", BLOBS, ids=lambda p: p.stem)
def test_scalar_and_batch_match_carm_query(blob):
    model = carm.Model(blob)
    rows = readouts(model)
    expected = run_query(blob, rows)
    assert len(expected) == len(rows)
    batch = model.eval(rows[:, 0], rows[:, 1], rows[:, 2], errors="keep")
    answered = 0
    for i, (want, (a, b, s)) in enumerate(zip(expected, rows)):
        assert carm.status_name(batch.status[i]) == want["status"], (i, want)
        if want["status"] != "ok":
            with pytest.raises(carm.EvalError) as e:
                model.eval(a, b, s)
            assert e.value.status == want["status"]
            assert np.all(batch.P[i] == 0)
            continue
        answered += 1
        pose = model.eval(a, b, s)
        for got in (pose, batch.pose(i)):
            for key in ("K", "R", "t", "P", "source_w", "detector_centre_w"):
                assert close(getattr(got, key), want[key]), (blob.stem, i, key)
            assert flag_names(got.flags) == want["flags"]
    assert answered >= len(rows) // 3, f"too few answered read-outs ({answered})"


@pytest.mark.parametrize("blob", BLOBS, ids=lambda p: p.stem)
def test_vectorised_identical_to_scalar(blob):
    model = carm.Model(blob.read_bytes())
    rows = readouts(model)
    batch = model.eval(rows[:, 0], rows[:, 1], rows[:, 2], errors="keep")
    for i, (a, b, s) in enumerate(rows):
        try:
            pose = model.eval(a, b, s)
        except carm.EvalError as e:
            assert e.code == batch.status[i] != 0
            continue
        assert batch.status[i] == 0 and batch.flags[i] == pose.flags
        for key in ("K", "R", "t", "P", "source_w", "detector_centre_w"):
            assert np.array_equal(getattr(batch, key)[i], getattr(pose, key)), key


def test_broadcast_and_raise():
    model = carm.Model(GOLDEN / "m3_deg4.carm")
    poses = model.eval(np.zeros((2, 3)), np.linspace(-10, 10, 3), 1000.0)
    assert poses.P.shape == (2, 3, 3, 4) and poses.ok.all()
    assert np.array_equal(poses.P[1, 2], model.eval(0.0, 10.0, 1000.0).P)
    with pytest.raises(carm.EvalError) as e:
        model.eval([0.0, 1.0, 2.0], [0.0, math.inf, 0.0], 1000.0)
    assert e.value.status == "nonfinite_input" and e.value.index == 1
    with pytest.raises(ValueError):
        model.eval([0.0], [0.0], [1000.0], errors="ignore")


def corrupted(blob):
    """(name, bytes) variants of a valid blob, each refused for a different reason."""
    good = blob.read_bytes()

    def fix_crc(b):
        return b[:-4] + zlib.crc32(b[:-4]).to_bytes(4, "little")

    yield "magic", b"X" + good[1:]
    yield "truncated", good[:20]
    yield "short_by_one", good[:-1]
    yield "crc", good[:40] + bytes([good[40] ^ 0x10]) + good[41:]
    for at in (8, 16, 24, 33, 60, len(good) // 2, len(good) - 12):  # CRC made valid again
        flipped = good[:at] + bytes([good[at] ^ 0xA5]) + good[at + 1:]
        yield f"flip{at}", fix_crc(flipped)


@needs_query
@pytest.mark.parametrize("blob", BLOBS, ids=lambda p: p.stem)
def test_load_errors_match_carm_query(blob, tmp_path):
    seen = 0
    for name, data in corrupted(blob):
        path = tmp_path / f"{name}.carm"
        path.write_bytes(data)
        r = subprocess.run([QUERY, str(path), "--alpha", "0", "--beta", "0", "--sid", "1000"],
                           capture_output=True, text=True)
        if r.returncode != 3:  # this flip happened to leave a valid model
            carm.Model(data)
            continue
        tail = r.stderr.strip().rsplit("not a valid .carm model: ", 1)[1]
        status, offset = tail.split(" at byte offset ")
        for source in (data, path):
            with pytest.raises(carm.LoadError) as e:
                carm.Model(source)
            assert (e.value.status, e.value.offset) == (status, int(offset)), name
            assert status in str(e.value) and offset in str(e.value)
        seen += 1
    assert seen >= 5


def test_model_arguments():
    with pytest.raises(TypeError):
        carm.Model(42)
    with pytest.raises(FileNotFoundError):
        carm.Model("/nonexistent/model.carm")
    with pytest.raises(carm.LoadError) as e:
        carm.Model(b"")
    assert e.value.status == "truncated" and e.value.offset == 0


def test_info_matches_json_twin():
    for blob in BLOBS:
        twin = json.loads(blob.with_suffix(".json").read_text())
        info = carm.Model(blob).info()
        assert info["kind"] == twin["MODL"]["model_kind"]
        assert info["kind_name"] == twin["MODL"]["model_kind_name"].replace("-", "_")
        assert (info["image_width"], info["image_height"]) == (
            twin["MODL"]["image_width"], twin["MODL"]["image_height"])
        assert info["pixel_pitch_mm"] == twin["MODL"]["pixel_pitch_mm"]


def world_points(pose, n=7, margin=0.0):
    """Points in front of the source: along rays through a pixel lattice, 30-80 % deep;
    margin > 0 spreads the lattice beyond the image (off the pixel borders)."""
    sid = np.linalg.norm(pose.detector_centre_w - pose.source_w)
    pts = []
    for u in np.linspace(-0.5 - margin, pose.width - 0.5 + margin * 0.9, n):
        for v in np.linspace(-0.5 - margin, pose.height - 0.5 + margin * 0.9, n):
            o, d = pose.backproject([u, v])
            pts.append(o + (0.3 + 0.5 * ((u + v) % 1.0)) * sid * d)
    return np.array(pts)


def test_project_against_P_and_in_image():
    model = carm.Model(GOLDEN / "m2_deg2.carm")
    pose = model.eval(20.0, -10.0, model.info()["sid_range_mm"][0])
    X = world_points(pose, margin=40.3)
    X = np.vstack([X, 3 * X - 2 * pose.source_w, 2 * pose.source_w - X[:3], [[np.nan, 0, 0]]])
    proj = pose.project(X)
    Xh = np.hstack([X, np.ones((len(X), 1))]) @ pose.P.T  # independent: numpy with P
    with np.errstate(invalid="ignore", divide="ignore"):
        ref = Xh[:, :2] / Xh[:, 2:]
    front = Xh[:, 2] > 0
    ok = proj.status == 0
    assert np.array_equal(ok, front & np.isfinite(X).all(axis=1))
    assert np.all(np.abs(proj.uv[ok] - ref[ok]) <= 1e-9 * np.maximum(1, np.abs(ref[ok])))
    # no point within rounding of a pixel border (the exact borders: tests/runtime)
    edges = np.abs(np.concatenate([ref[ok] + 0.5, ref[ok] - [pose.width - 0.5, pose.height - 0.5]]))
    assert edges.min() > 1e-6
    inside = ok & (ref[:, 0] >= -0.5) & (ref[:, 0] < pose.width - 0.5) & \
        (ref[:, 1] >= -0.5) & (ref[:, 1] < pose.height - 0.5)
    assert np.array_equal(proj.in_image, inside) and inside.any() and not inside.all()
    assert np.isnan(proj.uv[~ok]).all()
    names = {carm.status_name(s) for s in proj.status[~ok]}
    assert names == {"behind_source", "nonfinite_input"}
    for i in range(len(X)):  # batch vs scalar, bit for bit
        if ok[i]:
            assert np.array_equal(pose.project(X[i]), proj.uv[i])
        else:
            with pytest.raises(carm.ProjectError) as e:
                pose.project(X[i])
            assert e.value.code == proj.status[i]
    assert pose.project(X.reshape(-1, 1, 3)).uv.shape == (len(X), 1, 2)


def test_backproject_ray_projects_back():
    model = carm.Model(GOLDEN / "m3_deg4.carm")
    pose = model.eval(-25.0, 15.0, 1100.0)
    uv = np.array([[0.0, 0.0], [1023.0, 17.5], [400.25, 700.0]])
    origins, dirs = pose.backproject(uv)
    assert np.allclose(np.linalg.norm(dirs, axis=1), 1, atol=1e-14)
    assert np.array_equal(origins[0], pose.source_w)
    for o, d, want in zip(origins, dirs, uv):
        assert np.allclose(pose.project(o + 500 * d), want, atol=1e-9)
    with pytest.raises(carm.ProjectError) as e:
        pose.backproject([np.inf, 0])
    assert e.value.status == "nonfinite_input"


def test_gl_matrices_land_on_the_projected_pixel():
    model = carm.Model(GOLDEN / "per_view.carm")
    info = model.info()
    pose = model.eval(0.0, 0.0, info["sid_range_mm"][0])
    W, H = pose.width, pose.height
    V, Pr = pose.gl_view(), pose.gl_projection(100, 5000)
    assert np.array_equal(V.ravel(order="F"), pose.gl_view(flat=True))
    X = world_points(pose)
    clip = np.hstack([X, np.ones((len(X), 1))]) @ (Pr @ V).T
    ndc = clip[:, :3] / clip[:, 3:]
    window = np.column_stack([(ndc[:, 0] + 1) * W / 2, (ndc[:, 1] + 1) * H / 2])  # glViewport
    uv = pose.project(X).uv
    assert np.allclose(window[:, 0] - 0.5, uv[:, 0], atol=1e-9)
    assert np.allclose(H - window[:, 1] - 0.5, uv[:, 1], atol=1e-9)
    assert np.all(np.abs(ndc[:, 2]) < 1)
    cm = pose.colmajor()
    assert np.array_equal(cm["P"].reshape(3, 4, order="F"), pose.P)
    assert np.array_equal(cm["K"].reshape(3, 3, order="F"), pose.K)
    Rt = cm["Rt"].reshape(4, 4, order="F")
    assert np.array_equal(Rt[:3, :3], pose.R) and np.array_equal(Rt[:3, 3], pose.t)
    for near, far in ((0, 10), (10, 10), (math.nan, 10)):
        with pytest.raises(carm.ProjectError):
            pose.gl_projection(near, far)


def test_flags_and_names():
    model = carm.Model(GOLDEN / "m1_12views.carm")
    i = model.info()
    far = model.eval(i["alpha_range_deg"][1] + 30, 0.0, i["sid_range_mm"][0])
    assert far.outside_domain and far.not_calibrated_view
    assert far.flags == carm.FLAG_OUTSIDE_DOMAIN | carm.FLAG_NOT_CALIBRATED_VIEW
    assert carm.status_name(0) == "ok" and carm.status_name(6) == "crc"
    assert carm.runtime_version() == carm.__version__
