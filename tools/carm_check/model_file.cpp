#include "model_file.hpp"

#include "truth/truth.hpp"
#include "util/file_io.hpp"

#include <cmath>

namespace carm::fit {


ModelFile::ModelFile(const std::string& path) : path_(path), model_(new carm_model) {
  std::vector<std::uint8_t> bytes;
  try {
    bytes = read_file_bytes(path);
  } catch (const std::runtime_error& e) {
    throw ModelLoadError(std::string(e.what()) + " (the model file)");
  }
  std::size_t bad = 0;
  const carm_status st = carm_load(model_.get(), bytes.data(), bytes.size(), &bad);
  if (st != CARM_OK)
    throw ModelLoadError(path + ": not a loadable .carm model (" + carm_status_name(st) +
                         " at byte " + std::to_string(bad) + "); check it with "
                         "tools/carm_blob_dump.py");
  if (carm_get_info(model_.get(), &info_) != CARM_OK)
    throw ModelLoadError(path + ": the runtime cannot describe the loaded model");
}

carm_status ModelFile::view(double alpha_deg, double beta_deg, double sid_mm,
                            ViewGeometry* out) const {
  carm_pose p;
  const carm_status st = carm_eval(model_.get(), alpha_deg, beta_deg, sid_mm, &p);
  if (st != CARM_OK) return st;
  ViewGeometry g;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) {
      g.K(i, j) = p.K[i][j];
      g.R(i, j) = p.R[i][j];
    }
    for (int j = 0; j < 4; ++j) g.P(i, j) = p.P[i][j];
    g.t(i) = p.t[i];
    g.source_w(i) = p.source_w[i];
  }
  g.flags = p.flags;
  *out = g;
  return CARM_OK;
}

Vec3 ModelFile::isocentre() const {
  const double sid = 0.5 * (info_.sid_min_mm + info_.sid_max_mm);
  std::vector<Ray> rays;
  for (double a : even_steps(info_.alpha_min_deg, info_.alpha_max_deg, 5))
    for (double b : even_steps(info_.beta_min_deg, info_.beta_max_deg, 5)) {
      ViewGeometry g;
      if (view(a, b, sid, &g) == CARM_OK) rays.push_back(central_ray(g.P));
    }
  if (rays.empty())
    throw ModelLoadError(path_ + ": the model answers at no orientation of its own domain");
  return rays_centre(rays);
}

double px_to_iso_mm(double px, const ViewGeometry& view, const Vec3& isocentre) {
  return px * (view.source_w - isocentre).norm() / view.K(0, 0);
}

std::vector<double> even_steps(double lo, double hi, int n) {
  if (n <= 1 || !(hi > lo)) return {lo};
  std::vector<double> v;
  for (int i = 0; i < n; ++i) v.push_back(lo + (hi - lo) * i / (n - 1));
  return v;
}

}  // namespace carm::fit
