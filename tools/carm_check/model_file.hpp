// A .carm model as the console's software sees it: loaded and evaluated through the C
// runtime (include/carm/carm.h), the code an integrator links, so that carm-check and
// carm-diff judge exactly what is installed. (The fitter's reference_eval gives the same
// numbers; tests/runtime's golden vectors hold the two together.)
#pragma once

#include "carm/carm.h"
#include "model/model.hpp"

#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

namespace carm::fit {

// The file cannot be read or the runtime refuses the blob. The tools exit 3, as carm-query.
struct ModelLoadError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// The geometry of one view, from carm_eval.
struct ViewGeometry {
  Mat34 P = Mat34::Zero();  // K [R | t], world mm -> homogeneous px
  Mat3 K = Mat3::Identity(), R = Mat3::Identity();
  Vec3 t = Vec3::Zero();
  Vec3 source_w = Vec3::Zero();  // mm
  std::uint32_t flags = 0;       // CARM_FLAG_*
};

class ModelFile {
 public:
  // Reads and loads `path`; throws ModelLoadError naming the file, the runtime's status
  // name and the byte offset of the first bad field.
  explicit ModelFile(const std::string& path);

  const std::string& path() const { return path_; }
  const carm_info& info() const { return info_; }
  // The model kind as the fitter names it: "m1" .. "per-view", "flex".
  const char* kind_name() const { return model_kind_name(static_cast<ModelKind>(info_.kind)); }

  // The view at a console read-out. Returns the runtime's status; `out` is written on
  // CARM_OK only (e.g. CARM_ERR_SID_NOT_CALIBRATED for a fixed-focal model at another SID).
  carm_status view(double alpha_deg, double beta_deg, double sid_mm, ViewGeometry* out) const;

  // The model's isocentre, in its world frame: the point nearest (least squares) to the
  // central rays of a 5 x 5 grid over its (alpha, beta) domain at the middle of its SID
  // range; a domain of one orientation gives the point of that ray nearest to the world
  // origin (truth/truth.hpp rays_centre). Throws ModelLoadError when no grid view answers.
  Vec3 isocentre() const;

 private:
  std::string path_;
  std::unique_ptr<carm_model> model_;  // ~20 kB: on the heap, not the stack
  carm_info info_{};
};

// mm at the isocentre for a pixel figure of one view: px * d / f, where d is the distance
// from the view's source to the isocentre (mm) and f the focal length (px). This is
// px * pitch / M with M = f * pitch / d the magnification at the isocentre.
double px_to_iso_mm(double px, const ViewGeometry& view, const Vec3& isocentre);

// `n` values evenly over [lo, hi] (one value when lo == hi or n == 1).
std::vector<double> even_steps(double lo, double hi, int n);

}  // namespace carm::fit
