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
    case ModelKind::Flex: return "flex";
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

const char* flex_channel_name(int channel) {
  static const char* const names[kFlexChannels] = {"rot.x", "rot.y", "rot.z", "t.x", "t.y",
                                                   "t.z",   "focal", "aspect", "skew"};
  return channel >= 0 && channel < kFlexChannels ? names[channel] : "unknown";
}

const char* flex_basis_name(FlexBasisKind kind) {
  return kind == FlexBasisKind::Gravity ? "gravity" : "poly";
}

int FlexBasis::term_count(FlexBasisKind kind, int order) {
  if (order < 0) return 0;
  if (kind == FlexBasisKind::Poly) return AnglePoly::term_count(order);
  static const int gravity[3] = {1, 4, 9};
  return order <= 2 ? gravity[order] : 0;
}

std::vector<double> FlexBasis::eval(double alpha_deg, double beta_deg) const {
  if (kind == FlexBasisKind::Poly) {
    AnglePoly p;
    p.degree = order;
    p.alpha_c = alpha_c;
    p.alpha_s = alpha_s;
    p.beta_c = beta_c;
    p.beta_s = beta_s;
    return p.basis(alpha_deg, beta_deg);
  }
  // Gravity carried into the source-motion frame: the inverse alpha rotation, then the
  // inverse beta rotation (about the ref x axis).
  const Mat3 Ra = Eigen::AngleAxisd(alpha_deg * kDegToRad, gravity_axis).toRotationMatrix();
  const double b = beta_deg * kDegToRad, c = std::cos(b), s = std::sin(b);
  const Vec3 ga = Ra.transpose() * gravity_ref;
  const Vec3 g(ga.x(), c * ga.y() + s * ga.z(), -s * ga.y() + c * ga.z());
  std::vector<double> t = {1.0};
  if (order >= 1) t.insert(t.end(), {g.x(), g.y(), g.z()});
  if (order >= 2)
    t.insert(t.end(), {g.x() * g.x(), g.y() * g.y(), g.x() * g.y(), g.x() * g.z(), g.y() * g.z()});
  return t;
}

std::string FlexBasis::term_name(int j) const {
  if (kind == FlexBasisKind::Gravity) {
    static const char* const names[9] = {"1",     "gx",    "gy",    "gz",   "gx^2",
                                         "gy^2", "gx gy", "gx gz", "gy gz"};
    return j >= 0 && j < 9 ? names[j] : "?";
  }
  int n = 0;  // j = n (n + 1) / 2 + m for the term x^(n-m) y^m
  while ((n + 1) * (n + 2) / 2 <= j) ++n;
  const int m = j - n * (n + 1) / 2;
  auto power = [](const char* v, int e) {
    return e == 0 ? std::string() : e == 1 ? std::string(v) : std::string(v) + "^" + std::to_string(e);
  };
  const std::string x = power("x", n - m), y = power("y", m);
  if (x.empty() && y.empty()) return "1";
  return x.empty() ? y : y.empty() ? x : x + " " + y;
}

std::array<double, kFlexChannels> flex_channel_sums(const FlexCoefficients& coef,
                                                    const std::vector<double>& b) {
  std::array<double, kFlexChannels> v{};
  for (int c = 0; c < kFlexChannels; ++c)
    for (std::size_t j = 0; j < coef[c].size() && j < b.size(); ++j) v[c] += coef[c][j] * b[j];
  return v;
}

FlexValues flex_values(const FlexCoefficients& coef, const std::vector<double>& b) {
  const std::array<double, kFlexChannels> v = flex_channel_sums(coef, b);
  FlexValues out;
  out.rot = Vec3(v[kFlexRotX], v[kFlexRotY], v[kFlexRotZ]);
  out.t = Vec3(v[kFlexTX], v[kFlexTY], v[kFlexTZ]);
  out.focal = v[kFlexFocal];
  out.aspect = v[kFlexAspect];
  out.skew = v[kFlexSkew];
  return out;
}

std::uint32_t readout_flags(Readout r) {
  if (r == Readout::MirroredU) return kModelMirroredU;
  if (r == Readout::MirroredV) return kModelMirroredV;
  return 0;
}

Readout readout_of_flags(std::uint32_t flags) {
  if (flags & kModelMirroredU) return Readout::MirroredU;
  if (flags & kModelMirroredV) return Readout::MirroredV;
  return Readout::Proper;
}

EvalStatus reference_eval(const Model& m, double alpha_deg, double beta_deg, double sid_mm,
                          Pose* out) {
  if (!std::isfinite(alpha_deg) || !std::isfinite(beta_deg) || !std::isfinite(sid_mm))
    return EvalStatus::BadInput;
  Pose pose;
  const Domain& d = m.domain;
  double f = 0.0, u0 = 0.0, v0 = 0.0;
  FlexValues fv;  // zero: no correction (every kind but Flex)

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
    Mat4 T = T_w_cam(m.kin, alpha_deg, beta_deg);
    if (m.kind == ModelKind::Flex) {
      fv = m.flex.eval(alpha_deg, beta_deg);
      T = T * rigid(exp_so3(fv.rot), fv.t);  // MODEL.md: E0 Ealpha Ebeta Eac Eflex
    }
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

  const double fx = f * (1.0 + fv.focal), fy = fx * (1.0 + fv.aspect);
  if (!(fx > 0.0) || !(fy > 0.0)) return EvalStatus::BadPose;
  pose.K << fx, fv.skew, u0, 0, fy, v0, 0, 0, 1;
  pose.P.leftCols<3>() = pose.K * pose.R;
  pose.P.col(3) = pose.K * pose.t;
  pose.source_w = -pose.R.transpose() * pose.t;
  const Mat3 F = readout_flip(readout_of_flags(m.flags), static_cast<int>(m.image_width),
                              static_cast<int>(m.image_height));
  // The detector lies at depth fx * pitch; its centre pixel back-projected to that depth.
  const double z = fx * m.pixel_pitch_mm;
  const double uc = 0.5 * (m.image_width - 1.0), vc = 0.5 * (m.image_height - 1.0);
  const double yn = (vc - v0) / fy, xn = (uc - u0 - fv.skew * yn) / fx;
  const Vec3 centre_cam(xn * z, yn * z, z);
  pose.detector_centre_w = pose.R.transpose() * (centre_cam - pose.t);
  // K and P of the image as read out; R, t, source and detector centre stay the proper ones.
  pose.K = F * pose.K;  // an Eigen product: evaluated into a temporary, no aliasing
  pose.P = F * pose.P;

  if (alpha_deg < d.alpha_min_deg || alpha_deg > d.alpha_max_deg || beta_deg < d.beta_min_deg ||
      beta_deg > d.beta_max_deg || sid_mm < d.sid_min_mm || sid_mm > d.sid_max_mm)
    pose.flags |= kOutsideDomain;
  *out = pose;
  return EvalStatus::Ok;
}

}  // namespace carm::fit
