// Test support for carm-check and carm-diff: the exact model of a simulated C-arm, check
// views simulated from it, and the independent prediction of what a model error does to a
// check (linearised: the part of the error that no board pose explains).
#pragma once

#include "blob/blob.hpp"
#include "model/model.hpp"
#include "sim/sim.hpp"

#include <Eigen/Dense>
#include <cmath>
#include <fstream>
#include <string>
#include <vector>

namespace carm::fit::test {

// The default simulated C-arm with a constant principal point, so that an M3 model holds
// its geometry exactly (the simulator's sag is not a polynomial).
inline SimCarm flat_carm() {
  SimCarm c = default_carm();
  for (int i = 0; i < 4; ++i) c.sag.su[i] = c.sag.sv[i] = 0.0;
  return c;
}

// The calibrated views a blob lists (DOMN): a 3 x 3 grid over the angle domain at `sid_mm`.
inline void set_domain_views(Model* m, double sid_mm) {
  m->domain.views.clear();
  for (double a : {m->domain.alpha_min_deg, 0.0, m->domain.alpha_max_deg})
    for (double b : {m->domain.beta_min_deg, 0.0, m->domain.beta_max_deg})
      m->domain.views.push_back({a, b, sid_mm});
}

// That C-arm's exact M3 model over alpha, beta in [-40, 40] deg, SID 900..1200 mm.
inline Model exact_model(const SimCarm& c) {
  Model m;
  m.kind = ModelKind::M3;
  m.kin = c.kin;
  m.focal_kind = FocalKind::LinearSid;
  m.k_px_per_mm = c.k_px_per_mm();
  m.delta_mm = c.delta_mm;
  m.pixel_pitch_mm = c.pixel_pitch_mm;
  m.image_width = c.width;
  m.image_height = c.height;
  m.u0_poly.degree = m.v0_poly.degree = 0;
  m.u0_poly.coef = {c.sag.cu};
  m.v0_poly.coef = {c.sag.cv};
  m.domain.alpha_min_deg = m.domain.beta_min_deg = -40;
  m.domain.alpha_max_deg = m.domain.beta_max_deg = 40;
  m.domain.sid_min_mm = 900;
  m.domain.sid_max_mm = 1200;
  set_domain_views(&m, 1000.0);
  return m;
}

inline std::string write_model(const Model& m, const std::string& path) {
  const std::vector<std::uint8_t> bytes = encode_blob(m);
  std::ofstream(path, std::ios::binary).write(reinterpret_cast<const char*>(bytes.data()),
                                              static_cast<std::streamsize>(bytes.size()));
  return path;
}

// Three check views, far apart in alpha and beta, at SID 1000 mm.
inline std::vector<Orientation> three_views() { return {{-30, 0}, {0, 20}, {30, -20}}; }

inline Dataset check_views(const SimCarm& c, double noise_px, std::uint64_t seed,
                           const std::vector<Orientation>& at = three_views()) {
  SimOptions opt;
  opt.seed = seed;
  opt.noise_px = noise_px;
  opt.orientations = at;
  opt.sids = {1000.0};
  return simulate(c, opt);
}

// The rms residual (px) a noise-free check of `data` against `model` must show, predicted
// to first order without carm-check's code: d = the model's minus the true projections of
// every point with the board where the simulator put it (the world frame); J = d(model
// projections)/d(board pose) by central differences through reference_eval; the residual
// is the part of d outside J's column space, (I - J J^+) d.
inline double predicted_check_rms(const Model& model, const SimCarm& truth, const Dataset& data) {
  std::vector<Mat34> P;
  for (const DatasetView& v : data.views) {
    Pose pose;
    reference_eval(model, v.alpha_deg, v.beta_deg, v.sid_mm, &pose);
    P.push_back(pose.P);
  }
  auto stack = [&](const Eigen::Matrix<double, 6, 1>& x) {
    const Mat3 R = Eigen::AngleAxisd(x.head<3>().norm(), x.head<3>().norm() > 0
                                                             ? Vec3(x.head<3>().normalized())
                                                             : Vec3::UnitZ())
                       .toRotationMatrix();
    std::vector<double> out;
    for (std::size_t j = 0; j < data.views.size(); ++j)
      for (const ImagePoint& p : data.views[j].points) {
        Eigen::Vector2d uv;
        project(P[j], R * data.phantom.at(p.id) + x.tail<3>(), &uv);
        out.push_back(uv.x());
        out.push_back(uv.y());
      }
    return Eigen::Map<Eigen::VectorXd>(out.data(), static_cast<Eigen::Index>(out.size())).eval();
  };
  const Eigen::Matrix<double, 6, 1> zero = Eigen::Matrix<double, 6, 1>::Zero();
  const Eigen::VectorXd model_uv = stack(zero);
  Eigen::VectorXd true_uv(model_uv.size());
  Eigen::Index k = 0;
  for (const DatasetView& v : data.views) {
    const Mat34 Pt = truth.P(v.alpha_deg, v.beta_deg, v.sid_mm);
    for (const ImagePoint& p : v.points) {
      Eigen::Vector2d uv;
      project(Pt, data.phantom.at(p.id), &uv);
      true_uv(k++) = uv.x();
      true_uv(k++) = uv.y();
    }
  }
  Eigen::MatrixXd J(model_uv.size(), 6);
  for (int i = 0; i < 6; ++i) {
    Eigen::Matrix<double, 6, 1> h = zero;
    h(i) = i < 3 ? 1e-6 : 1e-4;  // rad, mm
    J.col(i) = (stack(h) - stack(-h)) / (2 * h(i));
  }
  const Eigen::VectorXd d = model_uv - true_uv;
  const Eigen::VectorXd rest = d - J * J.colPivHouseholderQr().solve(d);
  return std::sqrt(rest.squaredNorm() / (0.5 * static_cast<double>(d.size())));
}

}  // namespace carm::fit::test
