"""carm: calibrated C-arm projection geometry, the carm C99 runtime for Python.

    import carm
    model = carm.Model("model.carm")          # or carm.Model(blob_bytes)
    pose = model.eval(12.0, -7.0, 1000.0)     # alpha, beta (degrees), SID (mm)
    pose.P                                    # 3x4 numpy array, world mm -> homogeneous px
    poses = model.eval(alphas, betas, sids)   # arrays: one C call (carm_eval_batch)
    poses.P                                   # shape (n, 3, 4)

Every number comes from the C runtime (runtime/*.c compiled into carm._carm); this module
only shapes arrays and turns statuses into exceptions. docs/python.md is the reference.
"""
import os
from collections import namedtuple

import numpy as np

from . import _carm

__all__ = ["Model", "Pose", "Poses", "Projection", "Error", "LoadError", "EvalError",
           "ProjectError", "status_name", "FLAG_OUTSIDE_DOMAIN", "FLAG_NOT_CALIBRATED_VIEW",
           "KIND_NAMES", "__version__", "runtime_version"]

__version__ = _carm.HEADER_VERSION
FLAG_OUTSIDE_DOMAIN = _carm.FLAG_OUTSIDE_DOMAIN
FLAG_NOT_CALIBRATED_VIEW = _carm.FLAG_NOT_CALIBRATED_VIEW
KIND_NAMES = {1: "m1", 2: "m2", 3: "m3", 4: "dumay", 5: "per_view", 6: "flex"}
_OK = 0


def status_name(code):
    """The runtime's name of a status number ("ok", "crc", "behind_source", ...)."""
    return _carm.status_name(int(code))


def runtime_version():
    """carm_version_string() of the runtime compiled into this package."""
    return _carm.version_string()


class Error(Exception):
    """A runtime call failed. status: the status name; code: its number."""

    def __init__(self, message, code):
        super().__init__(message)
        self.code = int(code)
        self.status = status_name(code)


class LoadError(Error):
    """carm_load refused the blob. offset: the byte offset of the first bad field."""

    def __init__(self, source, code, offset):
        super().__init__(f"{source}: not a valid .carm model: {status_name(code)} at byte "
                         f"offset {offset}", code)
        self.offset = int(offset)
        self.source = source


class EvalError(Error):
    """carm_eval could not answer. index: the failing read-out's index in a batch (else None)."""

    def __init__(self, code, alpha, beta, sid, index=None):
        where = "" if index is None else f" (read-out {index})"
        super().__init__(f"cannot evaluate alpha {alpha!r} beta {beta!r} sid {sid!r}{where}: "
                         f"{status_name(code)}", code)
        self.index = index


class ProjectError(Error):
    """carm_project, carm_backproject or a renderer helper refused its input."""


def _check(code, what):
    if code != _OK:
        raise ProjectError(f"{what}: {status_name(code)}", code)


def _real_array(x, name):
    a = np.asarray(x, dtype=np.float64)
    if a.dtype != np.float64:
        raise TypeError(f"{name} must be numbers")
    return a


Projection = namedtuple("Projection", "uv in_image status")
Projection.__doc__ = """Points projected at once: uv (..., 2) pixels (NaN where a point does
not project), in_image (...) bool, status (...) runtime status numbers."""


class Pose:
    """The geometry at one read-out: K, R, t, P, source_w, detector_centre_w, flags."""

    __slots__ = ("_raw", "width", "height")

    def __init__(self, raw, width, height):
        self._raw = raw
        self.width = width
        self.height = height

    K = property(lambda self: self._raw.K, doc="3x3 intrinsics [[fx, s, u0], [0, fy, v0], [0, 0, 1]], px; fx = fy, s = 0 but for flex models")
    R = property(lambda self: self._raw.R, doc="3x3 world -> camera rotation")
    t = property(lambda self: self._raw.t, doc="world -> camera translation, mm")
    P = property(lambda self: self._raw.P, doc="3x4 K [R | t], world mm -> homogeneous px")
    source_w = property(lambda self: self._raw.source_w, doc="X-ray source in the world, mm")
    detector_centre_w = property(lambda self: self._raw.detector_centre_w,
                                 doc="detector point under pixel ((W-1)/2, (H-1)/2), mm")
    flags = property(lambda self: self._raw.flags, doc="FLAG_* bits")
    outside_domain = property(lambda self: bool(self._raw.flags & FLAG_OUTSIDE_DOMAIN))
    not_calibrated_view = property(lambda self: bool(self._raw.flags & FLAG_NOT_CALIBRATED_VIEW))

    def __repr__(self):
        return (f"carm.Pose(f={float(self.K[0, 0])!r}, source_w={self.source_w.tolist()!r}, "
                f"flags={self.flags})")

    def project(self, X):
        """World point(s), mm -> pixel(s). X of shape (3,): uv (2,), ProjectError when it
        does not project. X of shape (..., 3): a Projection (carm_project_batch, with the
        in-image flag of the model's image size)."""
        X = _real_array(X, "X")
        if X.shape == (3,):
            code, uv = self._raw.project(*X.tolist())
            _check(code, f"project {X.tolist()}")
            return uv
        if X.ndim < 1 or X.shape[-1] != 3:
            raise ValueError(f"X must have shape (3,) or (..., 3), got {X.shape}")
        shape = X.shape[:-1]
        flat = np.ascontiguousarray(X.reshape(-1, 3))
        code, uv, in_image, status = self._raw.project_batch(flat, self.width, self.height)
        _check(code, "project")
        uv[status != _OK] = np.nan
        return Projection(uv.reshape(shape + (2,)), in_image.astype(bool).reshape(shape),
                          status.reshape(shape))

    def backproject(self, uv):
        """Pixel (u, v) -> (origin_w, dir_w): the source and the unit direction towards the
        detector. uv of shape (..., 2) gives arrays (..., 3) (one C call per pixel)."""
        uv = _real_array(uv, "uv")
        if uv.ndim < 1 or uv.shape[-1] != 2:
            raise ValueError(f"uv must have shape (2,) or (..., 2), got {uv.shape}")
        flat = uv.reshape(-1, 2)
        origins = np.empty((len(flat), 3))
        dirs = np.empty((len(flat), 3))
        for i, (u, v) in enumerate(flat.tolist()):
            code, o, d = self._raw.backproject(u, v)
            _check(code, f"backproject ({u!r}, {v!r})")
            origins[i], dirs[i] = o, d
        shape = uv.shape[:-1]
        return origins.reshape(shape + (3,)), dirs.reshape(shape + (3,))

    def colmajor(self):
        """The column-major buffers of carm_colmajor (OpenGL / GLM layout), flat:
        {"K": (9,), "Rt": (16,), "P": (12,)}; M.reshape(rows, cols, order="F") is M."""
        code, K, Rt, P = self._raw.colmajor()
        _check(code, "colmajor")
        return {"K": K, "Rt": Rt, "P": P}

    def gl_view(self, flat=False):
        """OpenGL's view matrix (world -> eye, y up, looking down -z), carm_gl_view: a 4x4
        matrix, or with flat=True the column-major buffer of 16 to upload as it is."""
        code, m = self._raw.gl_view()
        _check(code, "gl_view")
        return m if flat else m.reshape(4, 4, order="F")

    def gl_projection(self, near_mm, far_mm, flat=False):
        """OpenGL's projection matrix (eye -> clip) for glViewport(0, 0, width, height),
        carm_gl_projection; near_mm, far_mm along the camera axis. 4x4, or flat=True."""
        code, m = self._raw.gl_projection(self.width, self.height, float(near_mm), float(far_mm))
        _check(code, f"gl_projection near {near_mm!r} far {far_mm!r}")
        return m if flat else m.reshape(4, 4, order="F")


class Poses:
    """Poses at many read-outs (one carm_eval_batch call): arrays K (..., 3, 3), R, t (..., 3),
    P (..., 3, 4), source_w, detector_centre_w, flags (...), status (...) (0 = answered; an
    unanswered read-out has zeros everywhere), ok (...) bool."""

    def __init__(self, shape, K, R, t, P, source_w, detector_centre_w, flags, status, width,
                 height):
        self.shape = shape
        self.K = K.reshape(shape + (3, 3))
        self.R = R.reshape(shape + (3, 3))
        self.t = t.reshape(shape + (3,))
        self.P = P.reshape(shape + (3, 4))
        self.source_w = source_w.reshape(shape + (3,))
        self.detector_centre_w = detector_centre_w.reshape(shape + (3,))
        self.flags = flags.reshape(shape)
        self.status = status.reshape(shape)
        self.ok = self.status == _OK
        self.width, self.height = width, height

    def __len__(self):
        return self.shape[0] if self.shape else 1

    def pose(self, index):
        """The Pose of one answered read-out (index into shape)."""
        if not self.ok[index]:
            raise Error(f"read-out {index} was not answered: {status_name(self.status[index])}",
                        self.status[index])
        raw = _carm.RawPose.from_arrays(self.K[index].ravel(), self.R[index].ravel(),
                                        self.t[index], self.P[index].ravel(),
                                        self.source_w[index], self.detector_centre_w[index],
                                        int(self.flags[index]))
        return Pose(raw, self.width, self.height)


class Model:
    """A loaded .carm model. source: a path (str or os.PathLike) or the blob's bytes
    (bytes, bytearray, memoryview). Raises LoadError (status, offset) on a bad blob."""

    def __init__(self, source):
        if isinstance(source, (bytes, bytearray, memoryview)):
            blob, name = bytes(source), "blob"
        elif isinstance(source, (str, os.PathLike)):
            with open(source, "rb") as f:
                blob = f.read()
            name = os.fspath(source)
        else:
            raise TypeError(f"carm.Model takes a path or bytes, not {type(source).__name__}")
        self._raw = _carm.RawModel()
        code, offset = self._raw.load(blob)
        if code != _OK:
            raise LoadError(name, code, offset)
        code, self._info = self._raw.info()
        if code != _OK:  # cannot happen after a successful load
            raise Error(f"{name}: carm_get_info: {status_name(code)}", code)
        self._info["kind_name"] = KIND_NAMES.get(self._info["kind"], "unknown")
        self.width = self._info["image_width"]
        self.height = self._info["image_height"]

    def info(self):
        """carm_get_info as a dict (kind, kind_name, image size, domain, META figures)."""
        return dict(self._info)

    def __repr__(self):
        return (f"carm.Model(kind={self._info['kind_name']}, "
                f"image={self.width}x{self.height})")

    def eval(self, alpha, beta, sid, errors="raise"):
        """The pose at console read-out(s): alpha, beta in degrees, sid in mm.

        Three scalars: a Pose (carm_eval); EvalError when the read-out is not answered.
        Arrays (broadcast together): Poses, from one carm_eval_batch call. errors="raise"
        raises EvalError for the first read-out not answered; errors="keep" returns them
        with their status (and zeros)."""
        if errors not in ("raise", "keep"):
            raise ValueError(f"errors must be 'raise' or 'keep', not {errors!r}")
        a, b, s = (_real_array(v, n) for v, n in ((alpha, "alpha"), (beta, "beta"), (sid, "sid")))
        if a.ndim == 0 and b.ndim == 0 and s.ndim == 0:
            code, raw = self._raw.eval(float(a), float(b), float(s))
            if code != _OK:
                raise EvalError(code, float(a), float(b), float(s))
            return Pose(raw, self.width, self.height)
        a, b, s = np.broadcast_arrays(a, b, s)
        shape = a.shape
        flat = [np.ascontiguousarray(v.ravel()) for v in (a, b, s)]
        first, *arrays = self._raw.eval_batch(*flat)
        status = arrays[-1]
        if first != _OK and errors == "raise":
            i = int(np.flatnonzero(status != _OK)[0])
            raise EvalError(first, float(flat[0][i]), float(flat[1][i]), float(flat[2][i]),
                            index=np.unravel_index(i, shape) if len(shape) > 1 else i)
        return Poses(shape, *arrays, self.width, self.height)
