"""Reads an RTK geometry XML with RTK itself and prints what RTK made of it, as JSON.

Usage: PYTHON rtk_read.py GEOMETRY.xml [POSES.json]   (PYTHON: the project venv with itk-rtk)
Prints {"rtk_version": ..., "projections": [{"matrix": 3x4, "sid", "sdd", "source": [x, y, z]}],
"general_form": [3x4, ...]}. POSES.json, a list of {"source", "detector", "row", "column"}
(world mm), is the baseline: RTK's own AddProjection(source, detector, row, column) of each,
whose matrices "general_form" lists.
Exit 77 (CTest's skip) when itk or its RTK module cannot be imported.
One process for every RTK call: importing itk's RTK takes about 12 s.
"""
import json
import sys

try:
    import itk
    from itk import RTK as rtk
except Exception as e:  # ImportError, or a broken wheel
    print("SKIP: itk-rtk is not importable here (%s: %s); run tools/setup for the venv"
          % (type(e).__name__, e), file=sys.stderr)
    sys.exit(77)


def general_form(poses):
    g = rtk.ThreeDCircularProjectionGeometry.New()
    out = []
    for i, pose in enumerate(poses):
        pt = [itk.Point[itk.D, 3]() for _ in range(2)]
        vec = [itk.Vector[itk.D, 3]() for _ in range(2)]
        for k in range(3):
            pt[0][k], pt[1][k] = pose["source"][k], pose["detector"][k]
            vec[0][k], vec[1][k] = pose["row"][k], pose["column"][k]
        if not g.AddProjection(pt[0], pt[1], vec[0], vec[1]):
            raise SystemExit("RTK's AddProjection refused pose %d" % i)
        m = g.GetMatrix(i)
        out.append([[float(m(r, c)) for c in range(4)] for r in range(3)])
    return out


def main(path, poses_path=None):
    reader = rtk.ThreeDCircularProjectionGeometryXMLFileReader.New()
    reader.SetFilename(path)
    reader.GenerateOutputInformation()  # raises on a file RTK refuses (e.g. Matrix mismatch)
    g = reader.GetOutputObject()
    sid = list(g.GetSourceToIsocenterDistances())
    sdd = list(g.GetSourceToDetectorDistances())
    out = []
    for i in range(len(sid)):
        m = g.GetMatrix(i)
        s = g.GetSourcePosition(i)
        out.append({"matrix": [[float(m(r, c)) for c in range(4)] for r in range(3)],
                    "sid": sid[i], "sdd": sdd[i],
                    "source": [float(s[k]) / float(s[3]) for k in range(3)]})
    try:
        from importlib.metadata import version
        rtk_version = version("itk-rtk")
    except Exception:
        rtk_version = "unknown"
    doc = {"rtk_version": rtk_version, "projections": out}
    if poses_path:
        with open(poses_path) as f:
            doc["general_form"] = general_form(json.load(f))
    print(json.dumps(doc))


if __name__ == "__main__":
    main(*sys.argv[1:3])
