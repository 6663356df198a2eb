// carm._carm: a thin nanobind layer over the C runtime (include/carm/*.h, runtime/*.c).
// Every call returns the runtime's status code next to its results; carm/__init__.py turns
// codes into exceptions. No math here: each number comes from a runtime function.
#include <nanobind/nanobind.h>
#include <nanobind/ndarray.h>
#include <nanobind/stl/pair.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/tuple.h>

#include <cstdint>
#include <cstring>
#include <vector>

#include "carm/carm.h"
#include "carm/carm_batch.h"
#include "carm/carm_render.h"

namespace nb = nanobind;

namespace {

using InArray = nb::ndarray<const double, nb::ndim<1>, nb::c_contig, nb::device::cpu>;
using InPoints = nb::ndarray<const double, nb::shape<-1, 3>, nb::c_contig, nb::device::cpu>;

// A new NumPy array of the given shape, not initialised (each caller writes every entry;
// zeroing 264 MB for 1e6 poses cost a third of the batch call); *data points at it.
template <class T>
nb::object new_array(std::initializer_list<size_t> shape, T **data) {
  size_t count = 1;
  for (size_t s : shape) count *= s;
  T *buf = new T[count ? count : 1];  // not zeroed: every caller writes all of it
  nb::capsule owner(buf, [](void *p) noexcept { delete[] static_cast<T *>(p); });
  *data = buf;
  return nb::ndarray<nb::numpy, T>(buf, shape, owner).cast();
}

// A copy of n values as an array of the given shape.
nb::object copy_array(std::initializer_list<size_t> shape, const double *src, size_t n) {
  double *dst = nullptr;
  nb::object a = new_array<double>(shape, &dst);
  std::memcpy(dst, src, n * sizeof(double));
  return a;
}

struct RawModel {
  carm_model m;
  RawModel() { std::memset(&m, 0, sizeof m); }  // zeroed: not loaded
};

struct RawPose {
  carm_pose p;
  RawPose() { std::memset(&p, 0, sizeof p); }
};

std::pair<int, size_t> load(RawModel &self, nb::bytes data) {
  size_t bad = 0;
  const carm_status s = carm_load(&self.m, data.c_str(), data.size(), &bad);
  return {static_cast<int>(s), bad};
}

nb::tuple info(const RawModel &self) {
  carm_info i;
  const carm_status s = carm_get_info(&self.m, &i);
  if (s != CARM_OK) return nb::make_tuple(static_cast<int>(s), nb::none());
  nb::dict d;
  d["kind"] = static_cast<int>(i.kind);
  d["version_minor"] = i.version_minor;
  d["dewarped"] = i.dewarped != 0;
  d["readout"] = i.readout == CARM_READOUT_MIRRORED_U   ? "mirrored-u"
                 : i.readout == CARM_READOUT_MIRRORED_V ? "mirrored-v"
                                                        : "proper";
  d["image_width"] = i.image_width;
  d["image_height"] = i.image_height;
  d["pixel_pitch_mm"] = i.pixel_pitch_mm;
  d["alpha_range_deg"] = nb::make_tuple(i.alpha_min_deg, i.alpha_max_deg);
  d["beta_range_deg"] = nb::make_tuple(i.beta_min_deg, i.beta_max_deg);
  d["sid_range_mm"] = nb::make_tuple(i.sid_min_mm, i.sid_max_mm);
  d["n_views"] = i.n_views;
  d["has_meta"] = i.has_meta != 0;
  d["created_unix_s"] = i.created_unix_s;
  d["dataset_sha256"] = nb::bytes(reinterpret_cast<const char *>(i.dataset_sha256), 32);
  d["rms_px"] = i.rms_px;
  d["mean_px"] = i.mean_px;
  d["max_px"] = i.max_px;
  d["n_points"] = i.n_points;
  d["n_rejected"] = i.n_rejected;
  d["seed"] = i.seed;
  d["device"] = std::string(i.device);
  d["phantom"] = std::string(i.phantom);
  d["fitter_version"] = std::string(i.fitter_version);
  d["truncated"] = i.truncated;
  return nb::make_tuple(static_cast<int>(s), d);
}

nb::tuple eval_one(const RawModel &self, double alpha, double beta, double sid) {
  RawPose out;
  const carm_status s = carm_eval(&self.m, alpha, beta, sid, &out.p);
  if (s != CARM_OK) return nb::make_tuple(static_cast<int>(s), nb::none());
  return nb::make_tuple(static_cast<int>(s), nb::cast(out));
}

// carm_eval_batch into fresh arrays: (first status, K, R, t, P, source_w,
// detector_centre_w, flags, status).
nb::tuple eval_batch(const RawModel &self, InArray alpha, InArray beta, InArray sid) {
  const size_t n = alpha.shape(0);
  if (beta.shape(0) != n || sid.shape(0) != n)
    throw nb::value_error("alpha, beta and sid must have the same length");
  carm_batch_out out;
  double *K, *R, *t, *P, *src, *det;
  uint32_t *flags;
  int32_t *status;
  nb::object aK = new_array<double>({n, 3, 3}, &K), aR = new_array<double>({n, 3, 3}, &R),
             at = new_array<double>({n, 3}, &t), aP = new_array<double>({n, 3, 4}, &P),
             asrc = new_array<double>({n, 3}, &src), adet = new_array<double>({n, 3}, &det),
             aflags = new_array<uint32_t>({n}, &flags), astatus = new_array<int32_t>({n}, &status);
  static_assert(sizeof(carm_status) == sizeof(int32_t), "carm_status is 32 bits");
  out.K = reinterpret_cast<double(*)[3][3]>(K);
  out.R = reinterpret_cast<double(*)[3][3]>(R);
  out.t = reinterpret_cast<double(*)[3]>(t);
  out.P = reinterpret_cast<double(*)[3][4]>(P);
  out.source_w = reinterpret_cast<double(*)[3]>(src);
  out.detector_centre_w = reinterpret_cast<double(*)[3]>(det);
  out.flags = flags;
  out.status = reinterpret_cast<carm_status *>(status);
  carm_status s;
  {
    nb::gil_scoped_release unlocked;  // the model is not modified: pure, reentrant
    s = carm_eval_batch(&self.m, n, alpha.data(), beta.data(), sid.data(), &out);
  }
  return nb::make_tuple(static_cast<int>(s), aK, aR, at, aP, asrc, adet, aflags, astatus);
}

RawPose pose_from(InArray K, InArray R, InArray t, InArray P, InArray src, InArray det,
                  uint32_t flags) {
  const InArray *parts[] = {&K, &R, &t, &P, &src, &det};
  const size_t sizes[] = {9, 9, 3, 12, 3, 3};
  RawPose out;
  double *dst[] = {&out.p.K[0][0], &out.p.R[0][0], out.p.t, &out.p.P[0][0], out.p.source_w,
                   out.p.detector_centre_w};
  for (int i = 0; i < 6; ++i) {
    if (parts[i]->shape(0) != sizes[i]) throw nb::value_error("pose array of the wrong size");
    std::memcpy(dst[i], parts[i]->data(), sizes[i] * sizeof(double));
  }
  out.p.flags = flags;
  return out;
}

nb::tuple project_one(const RawPose &self, double x, double y, double z) {
  const double X[3] = {x, y, z};
  double uv[2];
  const carm_status s = carm_project(&self.p, X, uv);
  if (s != CARM_OK) return nb::make_tuple(static_cast<int>(s), nb::none());
  return nb::make_tuple(static_cast<int>(s), copy_array({2}, uv, 2));
}

nb::tuple project_batch(const RawPose &self, InPoints X, uint32_t width, uint32_t height) {
  const size_t n = X.shape(0);
  double *uv;
  uint8_t *in;
  int32_t *status;
  nb::object auv = new_array<double>({n, 2}, &uv), ain = new_array<uint8_t>({n}, &in),
             astatus = new_array<int32_t>({n}, &status);
  carm_status s;
  {
    nb::gil_scoped_release unlocked;
    s = carm_project_batch(&self.p, width, height, reinterpret_cast<const double(*)[3]>(X.data()),
                           n, reinterpret_cast<double(*)[2]>(uv), in,
                           reinterpret_cast<carm_status *>(status));
  }
  return nb::make_tuple(static_cast<int>(s), auv, ain, astatus);
}

nb::tuple backproject_one(const RawPose &self, double u, double v) {
  const double uv[2] = {u, v};
  double o[3], d[3];
  const carm_status s = carm_backproject(&self.p, uv, o, d);
  if (s != CARM_OK) return nb::make_tuple(static_cast<int>(s), nb::none(), nb::none());
  return nb::make_tuple(static_cast<int>(s), copy_array({3}, o, 3), copy_array({3}, d, 3));
}

// The column-major buffers exactly as the C functions write them (flat arrays).
nb::tuple colmajor(const RawPose &self) {
  double K[9], Rt[16], P[12];
  const carm_status s = carm_colmajor(&self.p, K, Rt, P);
  if (s != CARM_OK) return nb::make_tuple(static_cast<int>(s), nb::none(), nb::none(), nb::none());
  return nb::make_tuple(static_cast<int>(s), copy_array({9}, K, 9), copy_array({16}, Rt, 16),
                        copy_array({12}, P, 12));
}

nb::tuple gl_view(const RawPose &self) {
  double m[16];
  const carm_status s = carm_gl_view(&self.p, m);
  if (s != CARM_OK) return nb::make_tuple(static_cast<int>(s), nb::none());
  return nb::make_tuple(static_cast<int>(s), copy_array({16}, m, 16));
}

nb::tuple gl_projection(const RawPose &self, uint32_t width, uint32_t height, double near_mm,
                        double far_mm) {
  double m[16];
  const carm_status s = carm_gl_projection(&self.p, width, height, near_mm, far_mm, m);
  if (s != CARM_OK) return nb::make_tuple(static_cast<int>(s), nb::none());
  return nb::make_tuple(static_cast<int>(s), copy_array({16}, m, 16));
}

}  // namespace

NB_MODULE(_carm, mod) {
  mod.doc() = "carm C runtime, low level (use the carm package)";
  nb::class_<RawModel>(mod, "RawModel")
      .def(nb::init<>())
      .def("load", &load)
      .def("info", &info)
      .def("eval", &eval_one)
      .def("eval_batch", &eval_batch);
  nb::class_<RawPose>(mod, "RawPose")
      .def(nb::init<>())
      .def_static("from_arrays", &pose_from)
      .def_prop_ro("K", [](const RawPose &p) { return copy_array({3, 3}, &p.p.K[0][0], 9); })
      .def_prop_ro("R", [](const RawPose &p) { return copy_array({3, 3}, &p.p.R[0][0], 9); })
      .def_prop_ro("t", [](const RawPose &p) { return copy_array({3}, p.p.t, 3); })
      .def_prop_ro("P", [](const RawPose &p) { return copy_array({3, 4}, &p.p.P[0][0], 12); })
      .def_prop_ro("source_w", [](const RawPose &p) { return copy_array({3}, p.p.source_w, 3); })
      .def_prop_ro("detector_centre_w",
                   [](const RawPose &p) { return copy_array({3}, p.p.detector_centre_w, 3); })
      .def_prop_ro("flags", [](const RawPose &p) { return p.p.flags; })
      .def("project", &project_one)
      .def("project_batch", &project_batch)
      .def("backproject", &backproject_one)
      .def("colmajor", &colmajor)
      .def("gl_view", &gl_view)
      .def("gl_projection", &gl_projection);
  mod.def("status_name", [](int s) { return std::string(carm_status_name(static_cast<carm_status>(s))); });
  mod.def("version_string", [] { return std::string(carm_version_string()); });
  mod.attr("FLAG_OUTSIDE_DOMAIN") = CARM_FLAG_OUTSIDE_DOMAIN;
  mod.attr("FLAG_NOT_CALIBRATED_VIEW") = CARM_FLAG_NOT_CALIBRATED_VIEW;
  mod.attr("HEADER_VERSION") = CARM_VERSION_STRING;
}
