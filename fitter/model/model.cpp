#include "model.hpp"

#include <cmath>
#include <limits>

namespace carm::fit {

namespace {

// Index of the calibrated view nearest to (alpha, beta) among those whose SID matches
// within sid_tol (any SID when sid_tol < 0); -1 when none does. Lowest index wins a tie.
int nearest_view(const Domain& d, double alpha_deg, double beta_deg, double sid_mm,
                 double sid_tol, double* dist_deg) {
  int best = -1;
  double best_d2 = std::numeric_limits<double>::infinity();
  for (std::size_t j = 0; j < d.views.size(); ++j) {
    const ViewKey& v = d.views[j];
    if (sid_tol >= 0.0 && std::fabs(sid_mm - v.sid_mm) > sid_tol) continue;
    const double da = alpha_deg - v.alpha_deg, db = beta_deg - v.beta_deg;
    const double d2 = da * da + db * db;
    if (d2 < best_d2) {
      best_d2 = d2;
      best = static_cast<int>(j);
    }
  }
  *dist_deg = std::sqrt(best_d2);
  return best;
}
}  // namespace

const char* model_kind_name(ModelKind kind) {
  switch (kind) {
    case ModelKind::M1: return "m1";
    case ModelKind::M2: return "m2";
    case ModelKind::M3: return "m3";
    case ModelKind::Dumay: return "dumay";
    case ModelKind::PerView: return "per-view";
  }
  return "unknown";
}

Mat4 ealpha(const Kinematics& k, double alpha_deg) {
  const Mat3 Ra = Eigen::AngleAxisd(alpha_deg * kDegToRad, k.a).toRotationMatrix();
  return rigid(Ra, k.p - Ra * k.p);
}

Mat4 ebeta(double r, double beta_deg) {
  const double b = beta_deg * kDegToRad, c = std::cos(b), s = std::sin(b);
  Mat4 T = Mat4::Identity();
  T(1, 1) = c;
  T(1, 2) = -s;
  T(2, 1) = s;
  T(2, 2) = c;
  T(1, 3) = r * s;
  T(2, 3) = r - r * c;
  return T;
}

Mat4 T_w_cam(const Kinematics& k, double alpha_deg, double beta_deg) {
  return rigid(k.E0_R, k.E0_t) * ealpha(k, alpha_deg) * ebeta(k.r, beta_deg) *
         rigid(k.Eac, Vec3::Zero());
}

double AnglePoly::eval(double alpha_deg, double beta_deg) const {
  const std::vector<double> b = basis(alpha_deg, beta_deg);
  double s = 0.0;
  for (std::size_t j = 0; j < b.size() && j < coef.size(); ++j) s += coef[j] * b[j];
  return s;
}

std::vector<double> AnglePoly::basis(double alpha_deg, double beta_deg) const {
  const double x = (alpha_deg - alpha_c) / alpha_s, y = (beta_deg - beta_c) / beta_s;
  std::vector<double> b;
  b.reserve(term_count(degree));
  for (int n = 0; n <= degree; ++n)
    for (int m = 0; m <= n; ++m) b.push_back(std::pow(x, n - m) * std::pow(y, m));
  return b;
}

EvalStatus reference_eval(const Model& m, double alpha_deg, double beta_deg, double sid_mm,
                          Pose* out) {
  if (!std::isfinite(alpha_deg) || !std::isfinite(beta_deg) || !std::isfinite(sid_mm))
    return EvalStatus::BadInput;
  Pose pose;
  const Domain& d = m.domain;
  double f = 0.0, u0 = 0.0, v0 = 0.0;

  if (m.kind == ModelKind::PerView) {
    double dist = 0.0;
    const int j = nearest_view(d, alpha_deg, beta_deg, sid_mm, d.sid_tol_mm, &dist);
    if (j < 0) return EvalStatus::SidNotCalibrated;
    const PerViewCamera& c = m.view_cams[j];
    f = c.f;
    u0 = c.u0;
    v0 = c.v0;
    pose.R = c.R;
    pose.t = c.t;
    if (dist > d.angle_tol_deg) pose.flags |= kNotCalibratedView;
  } else {
    const Mat4 T = T_w_cam(m.kin, alpha_deg, beta_deg);
    pose.R = T.topLeftCorner<3, 3>().transpose();
    pose.t = -pose.R * T.topRightCorner<3, 1>();
    if (m.focal_kind == FocalKind::Fixed) {
      if (std::fabs(sid_mm - m.sid_cal_mm) > d.sid_tol_mm) return EvalStatus::SidNotCalibrated;
      f = m.f_px;
    } else {
      f = m.k_px_per_mm * (sid_mm + m.delta_mm);
      if (!(f > 0.0)) return EvalStatus::SidNotCalibrated;  // sid <= -delta: no real C-arm
    }
    if (m.kind == ModelKind::M1) {
      double dist = 0.0;
      const int j = nearest_view(d, alpha_deg, beta_deg, sid_mm, -1.0, &dist);
      if (j < 0) return EvalStatus::SidNotCalibrated;
      u0 = m.view_pp[j].x();
      v0 = m.view_pp[j].y();
      if (dist > d.angle_tol_deg) pose.flags |= kNotCalibratedView;
    } else {
      u0 = m.u0_poly.eval(alpha_deg, beta_deg);
      v0 = m.v0_poly.eval(alpha_deg, beta_deg);
    }
  }

  pose.K << f, 0, u0, 0, f, v0, 0, 0, 1;
  pose.P.leftCols<3>() = pose.K * pose.R;
  pose.P.col(3) = pose.K * pose.t;
  pose.source_w = -pose.R.transpose() * pose.t;
  const double z = f * m.pixel_pitch_mm;
  const double uc = 0.5 * (m.image_width - 1.0), vc = 0.5 * (m.image_height - 1.0);
  const Vec3 centre_cam((uc - u0) / f * z, (vc - v0) / f * z, z);
  pose.detector_centre_w = pose.R.transpose() * (centre_cam - pose.t);

  if (alpha_deg < d.alpha_min_deg || alpha_deg > d.alpha_max_deg || beta_deg < d.beta_min_deg ||
      beta_deg > d.beta_max_deg || sid_mm < d.sid_min_mm || sid_mm > d.sid_max_mm)
    pose.flags |= kOutsideDomain;
  *out = pose;
  return EvalStatus::Ok;
}

}  // namespace carm::fit
