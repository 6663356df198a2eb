#include "calib/chain_problem.hpp"

#include <algorithm>
#include <cmath>

namespace carm::fit {

namespace {

// Rotation of angle b about the x axis (the Ebeta of model.cpp).
Mat3 rot_x(double b) {
  const double c = std::cos(b), s = std::sin(b);
  Mat3 R;
  R << 1, 0, 0, 0, c, -s, 0, s, c;
  return R;
}

// M skew(v) for a 2 x 3 M: row i is m_i x v. Each entry of the full product is a sum of
// three terms one of which is 0 (skew's diagonal), so these two-term sums are the same
// numbers, bit for bit, at a third fewer products and no call into Eigen's product loop.
Eigen::Matrix<double, 2, 3> times_skew(const Eigen::Matrix<double, 2, 3>& M, const Vec3& v) {
  Eigen::Matrix<double, 2, 3> out;
  for (int i = 0; i < 2; ++i) {
    out(i, 0) = M(i, 1) * v.z() - M(i, 2) * v.y();
    out(i, 1) = M(i, 2) * v.x() - M(i, 0) * v.z();
    out(i, 2) = M(i, 0) * v.y() - M(i, 1) * v.x();
  }
  return out;
}

// skew(q) G for a 3 x 2 G: column j is q x g_j (the same two-term sums as above).
Eigen::Matrix<double, 3, 2> skew_times(const Vec3& q, const Eigen::Matrix<double, 3, 2>& G) {
  Eigen::Matrix<double, 3, 2> out;
  for (int j = 0; j < 2; ++j) {
    out(0, j) = q.y() * G(2, j) - q.z() * G(1, j);
    out(1, j) = q.z() * G(0, j) - q.x() * G(2, j);
    out(2, j) = q.x() * G(1, j) - q.y() * G(0, j);
  }
  return out;
}
}  // namespace

Eigen::Matrix<double, 3, 2> tangent_basis(const Vec3& a) {
  int i = 0;
  a.cwiseAbs().minCoeff(&i);
  const Vec3 e = Vec3::Unit(i);
  const Vec3 b1 = a.cross(e).normalized();
  const Vec3 b2 = a.cross(b1);
  Eigen::Matrix<double, 3, 2> B;
  B << b1, b2;
  return B;
}

ChainProblem::ChainProblem(const ChainData* data, const ChainConfig& cfg,
                           const ChainState& start)
    : data_(data), cfg_(cfg), state_(start), saved_(start) {
  off_focal_ = 14;
  const int nf = cfg.focal == FocalKind::Fixed ? 1 : 2;
  off_u_ = off_focal_ + nf;
  if (!cfg.pp_per_view) {
    nu_ = AnglePoly::term_count(cfg.deg_u);
    nv_ = AnglePoly::term_count(cfg.deg_v);
  }
  off_v_ = off_u_ + nu_;
  off_flex_ = off_v_ + nv_;
  const int nb = cfg.flex_basis.term_count();
  for (int c = 0; c < kFlexChannels; ++c) {
    off_channel_[c] = off_flex_ + n_flex_;
    const int n = std::min(std::max(cfg.flex_terms[c], 0), nb);
    cfg_.flex_terms[c] = n;
    n_flex_ += n;
    state_.flex[c].resize(n, 0.0);
  }
  n_global_ = off_flex_ + n_flex_;
  flex_basis_.resize(data->views.size());
  if (n_flex_ > 0)
    for (std::size_t j = 0; j < data->views.size(); ++j)
      flex_basis_[j] = cfg.flex_basis.eval(data->views[j].alpha_deg, data->views[j].beta_deg);
  state_.cu.resize(nu_, 0.0);
  state_.cv.resize(nv_, 0.0);
  if (cfg.pp_per_view) state_.pp.resize(data->views.size(), Eigen::Vector2d::Zero());
  state_.kin.p.y() = 0;
  if (cfg.tie_p_to_r) state_.kin.p = Vec3(0, 0, state_.kin.r);
  saved_ = state_;
}

double ChainProblem::focal(const ChainView& v) const {
  return cfg_.focal == FocalKind::Fixed ? state_.f : state_.k * (v.sid_mm + state_.delta);
}

Eigen::Vector2d ChainProblem::principal_point(int j) const {
  if (cfg_.pp_per_view) return state_.pp[j];
  const ChainView& v = data_->views[j];
  double u = 0, w = 0;
  for (int i = 0; i < nu_; ++i) u += state_.cu[i] * v.basis_u[i];
  for (int i = 0; i < nv_; ++i) w += state_.cv[i] * v.basis_v[i];
  return {u, w};
}

FlexValues ChainProblem::flex_values(int j) const {
  return n_flex_ == 0 ? FlexValues{} : carm::fit::flex_values(state_.flex, flex_basis_[j]);
}

Mat3 ChainProblem::intrinsics(int j) const {
  const FlexValues fv = flex_values(j);
  const double fx = focal(data_->views[j]) * (1.0 + fv.focal), fy = fx * (1.0 + fv.aspect);
  const Eigen::Vector2d pp = principal_point(j);
  Mat3 K;
  K << fx, fv.skew, pp.x(), 0, fy, pp.y(), 0, 0, 1;
  return K;
}

void ChainProblem::prior(double* r, double* J) const {
  const int ng = n_global_;
  int k = 0;
  for (int c = 0; c < kFlexChannels; ++c) {
    const double w = cfg_.flex_prior_scale[c] > 0 ? 1.0 / cfg_.flex_prior_scale[c] : 0.0;
    for (int t = 0; t < cfg_.flex_terms[c]; ++t, ++k) {
      r[k] = w * state_.flex[c][t];
      J[static_cast<std::size_t>(k) * ng + off_channel_[c] + t] = w;
    }
  }
}

void ChainProblem::evaluate(bool with_jacobian, solve::ResidualSink& sink) const {
  const Kinematics& k = state_.kin;
  const int ng = n_global_;
  std::vector<double> Jg(with_jacobian ? 2 * ng : 0, 0.0);
  double Jl[4] = {1, 0, 0, 1};
  const Mat3 R0t = k.E0_R.transpose(), Ract = k.Eac.transpose();
  const Eigen::Matrix<double, 3, 2> B = tangent_basis(k.a);
  const Vec3 p = cfg_.tie_p_to_r ? Vec3(0, 0, k.r) : Vec3(k.p.x(), 0, k.p.z());
  const Vec3 O(0, 0, k.r);

  for (int j = 0; j < static_cast<int>(data_->views.size()); ++j) {
    const ChainView& v = data_->views[j];
    const double al = v.alpha_deg * kDegToRad, be = v.beta_deg * kDegToRad;
    const Vec3 phi = al * k.a;
    const Mat3 Rat = exp_so3(phi).transpose();
    const Mat3 Rbt = rot_x(be).transpose();
    const double f = focal(v);
    const Eigen::Vector2d pp = principal_point(j);
    // Per-view constants of the chain derivative.
    const Mat3 A2 = Ract * Rbt;   // d Xc / d X_a
    const Mat3 A1 = A2 * Rat;     // d Xc / d X_ref
    const Mat3 M = A1 * R0t;      // world -> camera rotation
    const Mat3 dXc_dt0 = -M;
    Vec3 dXc_dr = Ract * (Mat3::Identity() - Rbt).col(2);
    if (cfg_.tie_p_to_r) dXc_dr += A2 * (Mat3::Identity() - Rat).col(2);
    const Mat3 IRa = A2 * (Mat3::Identity() - Rat);
    const Eigen::Matrix<double, 3, 2> Ga = so3_right_jacobian(phi) * al * B;
    const Eigen::Vector3d ref_off = -R0t * k.E0_t;
    // Flex: Xf = Rf^T (Xc - tf), K with fx = f (1 + df), fy = fx (1 + aspect), skew s.
    const bool flex = n_flex_ > 0;
    const FlexValues fv = flex_values(j);
    const Mat3 Rft = flex ? Mat3(exp_so3(fv.rot).transpose()) : Mat3::Identity();
    const Mat3 Jrm = flex ? so3_right_jacobian(-fv.rot) : Mat3::Identity();
    const double fx = f * (1.0 + fv.focal), fy = fx * (1.0 + fv.aspect);
    const std::vector<double>& bf = flex_basis_[j];

    for (int i = v.begin; i < v.end; ++i) {
      const Vec3 Xref = R0t * data_->X[i] + ref_off;
      const Vec3 q = Rat * (Xref - p);
      const Vec3 Xa = q + p;
      const Vec3 Xm = Rbt * (Xa - O) + O;
      const Vec3 Xc = Ract * Xm;
      const Vec3 Y = flex ? Vec3(Xc - fv.t) : Xc;
      const Vec3 Xf = flex ? Vec3(Rft * Y) : Xc;
      double r[2];
      const bool front = Xf.z() > 1e-6;
      if (front && flex) {
        const double xn = Xf.x() / Xf.z(), yn = Xf.y() / Xf.z();
        r[0] = fx * xn + fv.skew * yn + pp.x() - data_->uv[i].x();
        r[1] = fy * yn + pp.y() - data_->uv[i].y();
      } else if (front) {
        r[0] = f * Xc.x() / Xc.z() + pp.x() - data_->uv[i].x();
        r[1] = f * Xc.y() / Xc.z() + pp.y() - data_->uv[i].y();
      } else {
        r[0] = r[1] = 1e6;
      }
      if (!with_jacobian) {
        sink.add(i, j, r, nullptr, nullptr);
        continue;
      }
      if (!front) {
        std::fill(Jg.begin(), Jg.end(), 0.0);
        const double zero[4] = {0, 0, 0, 0};
        sink.add(i, j, r, Jg.data(), zero);
        continue;
      }
      const double iz = 1.0 / Xf.z();
      // P: d(u, v) / d Xc, through the flex correction when there is one.
      Eigen::Matrix<double, 2, 3> P;
      Eigen::Matrix<double, 2, 3> Pf;  // d(u, v) / d Xf
      Eigen::Vector2d dfv(Xc.x() * iz, Xc.y() * iz);  // d(u, v) / d f (the focal law's f)
      if (flex) {
        const double xn = Xf.x() * iz, yn = Xf.y() * iz;
        Pf << fx * iz, fv.skew * iz, -(fx * xn + fv.skew * yn) * iz, 0, fy * iz, -fy * yn * iz;
        P = Pf * Rft;
        dfv = Eigen::Vector2d((1.0 + fv.focal) * xn, (1.0 + fv.focal) * (1.0 + fv.aspect) * yn);
      } else {
        P << f * iz, 0, -f * Xc.x() * iz * iz, 0, f * iz, -f * Xc.y() * iz * iz;
      }
      Eigen::Map<Eigen::Matrix<double, 2, Eigen::Dynamic, Eigen::RowMajor>> J(Jg.data(), 2, ng);
      const Eigen::Matrix<double, 2, 3> PA1 = P * A1;
      J.block<2, 3>(0, 0) = times_skew(PA1, Xref);
      J.block<2, 3>(0, 3) = P * dXc_dt0;
      J.col(6) = P * dXc_dr;
      J.block<2, 2>(0, 7) = (P * A2) * skew_times(q, Ga);
      if (cfg_.tie_p_to_r) {
        J.block<2, 2>(0, 9).setZero();
      } else {
        J.col(9) = P * IRa.col(0);
        J.col(10) = P * IRa.col(2);
      }
      J.block<2, 3>(0, 11) = times_skew(P, Xc);
      if (cfg_.focal == FocalKind::Fixed) {
        J.col(off_focal_) = dfv;
      } else {
        J.col(off_focal_) = dfv * (v.sid_mm + state_.delta);
        J.col(off_focal_ + 1) = dfv * state_.k;
      }
      for (int t = 0; t < nu_; ++t) {
        J(0, off_u_ + t) = v.basis_u[t];
        J(1, off_u_ + t) = 0;
      }
      for (int t = 0; t < nv_; ++t) {
        J(0, off_v_ + t) = 0;
        J(1, off_v_ + t) = v.basis_v[t];
      }
      if (flex) {
        const double xn = Xf.x() * iz, yn = Xf.y() * iz;
        // d Xf / d rot = Rf^T [Y]x Jr(-rot); d Xf / d t = -Rf^T.
        const Eigen::Matrix<double, 2, 3> Jrot = Pf * (Rft * skew(Y) * Jrm);
        const Eigen::Matrix<double, 2, 3> Jt = -P;
        const Eigen::Vector2d Jfoc(f * xn, f * (1.0 + fv.aspect) * yn);
        const Eigen::Vector2d Jasp(0, fx * yn), Jskew(yn, 0);
        for (int c = 0; c < kFlexChannels; ++c) {
          Eigen::Vector2d d;
          if (c <= kFlexRotZ) d = Jrot.col(c - kFlexRotX);
          else if (c <= kFlexTZ) d = Jt.col(c - kFlexTX);
          else if (c == kFlexFocal) d = Jfoc;
          else if (c == kFlexAspect) d = Jasp;
          else d = Jskew;
          for (int t = 0; t < cfg_.flex_terms[c]; ++t) {
            J(0, off_channel_[c] + t) = d.x() * bf[t];
            J(1, off_channel_[c] + t) = d.y() * bf[t];
          }
        }
      }
      sink.add(i, j, r, Jg.data(), Jl);
    }
  }
}

void ChainProblem::plus(const double* dg, const double* dl) {
  Kinematics& k = state_.kin;
  k.E0_R = k.E0_R * exp_so3(Vec3(dg[0], dg[1], dg[2]));
  k.E0_t += Vec3(dg[3], dg[4], dg[5]);
  k.r += dg[6];
  k.a = (k.a + tangent_basis(k.a) * Eigen::Vector2d(dg[7], dg[8])).normalized();
  if (cfg_.tie_p_to_r) {
    k.p = Vec3(0, 0, k.r);
  } else {
    k.p.x() += dg[9];
    k.p.z() += dg[10];
    k.p.y() = 0;
  }
  k.Eac = k.Eac * exp_so3(Vec3(dg[11], dg[12], dg[13]));
  if (cfg_.focal == FocalKind::Fixed) {
    state_.f += dg[off_focal_];
  } else {
    state_.k += dg[off_focal_];
    state_.delta += dg[off_focal_ + 1];
  }
  for (int t = 0; t < nu_; ++t) state_.cu[t] += dg[off_u_ + t];
  for (int t = 0; t < nv_; ++t) state_.cv[t] += dg[off_v_ + t];
  for (int c = 0; c < kFlexChannels; ++c)
    for (int t = 0; t < cfg_.flex_terms[c]; ++t) state_.flex[c][t] += dg[off_channel_[c] + t];
  if (cfg_.pp_per_view && dl)
    for (std::size_t j = 0; j < state_.pp.size(); ++j)
      state_.pp[j] += Eigen::Vector2d(dl[2 * j], dl[2 * j + 1]);
}

std::vector<std::string> ChainProblem::names() const {
  std::vector<std::string> n = {"E0.rot.x", "E0.rot.y", "E0.rot.z", "E0.t.x", "E0.t.y",
                                "E0.t.z",   "r",        "a.d1",     "a.d2",   "p.x",
                                "p.z",      "Eac.rot.x", "Eac.rot.y", "Eac.rot.z"};
  if (cfg_.focal == FocalKind::Fixed) {
    n.push_back("f");
  } else {
    n.push_back("k");
    n.push_back("delta");
  }
  for (int t = 0; t < nu_; ++t) n.push_back("u0[" + std::to_string(t) + "]");
  for (int t = 0; t < nv_; ++t) n.push_back("v0[" + std::to_string(t) + "]");
  for (int c = 0; c < kFlexChannels; ++c)
    for (int t = 0; t < cfg_.flex_terms[c]; ++t)
      n.push_back(std::string("flex.") + flex_channel_name(c) + "[" +
                  cfg_.flex_basis.term_name(t) + "]");
  return n;
}

std::pair<int, int> ChainProblem::block(const std::string& name) const {
  const bool fixed_f = cfg_.focal == FocalKind::Fixed;
  if (name == "E0.rot") return {0, 3};
  if (name == "E0.t") return {3, 3};
  if (name == "E0") return {0, 6};
  if (name == "r") return {6, 1};
  if (name == "a") return {7, 2};
  if (name == "p") return {9, 2};
  if (name == "Eac") return {11, 3};
  if (name == "kinematics") return {0, 14};  // E0 .. Eac: the chain, the same in every model
  if (name == "f") return {off_focal_, fixed_f ? 1 : 0};
  if (name == "k") return {off_focal_, fixed_f ? 0 : 1};
  if (name == "delta") return {off_focal_ + 1, fixed_f ? 0 : 1};
  if (name == "u0") return {off_u_, nu_};
  if (name == "v0") return {off_v_, nv_};
  if (name == "flex") return {off_flex_, n_flex_};
  for (int c = 0; c < kFlexChannels; ++c)
    if (name == std::string("flex.") + flex_channel_name(c)) return {off_channel_[c], cfg_.flex_terms[c]};
  return {0, 0};
}

std::vector<bool> ChainProblem::mask(const std::vector<std::string>& fixed_blocks) const {
  std::vector<bool> m(n_global_, false);
  for (const std::string& b : fixed_blocks) {
    const auto [off, n] = block(b);
    for (int i = 0; i < n; ++i) m[off + i] = true;
  }
  if (cfg_.tie_p_to_r) m[9] = m[10] = true;
  return m;
}

}  // namespace carm::fit
