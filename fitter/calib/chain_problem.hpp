// The reprojection error (22) of the kinematic chain T_w_cam = E0 Ealpha Ebeta Eac with its
// analytic Jacobian, as a solve::BlockProblem. One group per view; the local block is the
// view's principal point (M1) or empty (principal point from polynomials, M2/M3/Dumay).
//
// Global tangent layout (see ChainProblem::names()):
//   E0.rot 3 (right increment R0 <- R0 Exp(w)), E0.t 3, r 1, a 2 (a <- normalize(a + B d),
//   B an orthonormal basis of a's tangent plane), p 2 (p.x, p.z; p.y = 0), Eac 3 (right
//   increment), then f 1 (Fixed) or k 1, delta 1 (LinearSid), then u0 poly, v0 poly terms,
//   then the flex coefficients channel by channel (model kind Flex; MODEL.md "flex").
#pragma once

#include "model/model.hpp"
#include "solve/block_lm.hpp"

#include <array>
#include <string>
#include <vector>

namespace carm::fit {

struct ChainView {
  double alpha_deg = 0, beta_deg = 0, sid_mm = 0;
  int dataset_index = -1;
  int begin = 0, end = 0;  // the view's points in ChainData::X / uv
  std::vector<double> basis_u, basis_v;  // polynomial monomials at (alpha, beta)
};

struct ChainData {
  std::vector<ChainView> views;
  std::vector<Vec3> X;              // world mm
  std::vector<Eigen::Vector2d> uv;  // observed px
  std::vector<int> point_id;        // control-point id of each point
};

struct ChainConfig {
  FocalKind focal = FocalKind::Fixed;
  bool pp_per_view = true;  // M1: local (u0, v0) per view; else polynomials
  int deg_u = 0, deg_v = 0;
  bool tie_p_to_r = false;  // Dumay: the alpha axis passes through O = (0, 0, r)
  // Flex: the basis and the number of its terms each channel uses (0: channel absent), and
  // the prior's scale per channel (a coefficient of that size costs one pixel squared).
  FlexBasis flex_basis;
  std::array<int, kFlexChannels> flex_terms{};
  std::array<double, kFlexChannels> flex_prior_scale{};
  bool has_flex() const {
    for (int n : flex_terms)
      if (n > 0) return true;
    return false;
  }
};

struct ChainState {
  Kinematics kin;  // kin.p.y() is kept 0
  double f = 1000, k = 5, delta = 0;
  std::vector<double> cu, cv;       // polynomial coefficients
  std::vector<Eigen::Vector2d> pp;  // per view, when pp_per_view
  FlexCoefficients flex;  // coefficients per channel
};

// Orthonormal basis (3 x 2) of the plane orthogonal to the unit vector a; a deterministic
// function of a, so the Jacobian and plus() agree.
Eigen::Matrix<double, 3, 2> tangent_basis(const Vec3& a);

class ChainProblem final : public solve::BlockProblem {
 public:
  ChainProblem(const ChainData* data, const ChainConfig& cfg, const ChainState& start);

  int global_dim() const override { return n_global_; }
  int group_count() const override { return static_cast<int>(data_->views.size()); }
  int local_dim() const override { return cfg_.pp_per_view ? 2 : 0; }
  int point_count() const override { return static_cast<int>(data_->X.size()); }
  void evaluate(bool with_jacobian, solve::ResidualSink& sink) const override;
  void plus(const double* dg, const double* dl) override;
  int prior_count() const override { return n_flex_; }
  void prior(double* r, double* J) const override;
  void save() override { saved_ = state_; }
  void restore() override { state_ = saved_; }

  const ChainState& state() const { return state_; }
  void set_state(const ChainState& s) { state_ = s; }
  const ChainConfig& config() const { return cfg_; }
  const ChainData& data() const { return *data_; }

  // Name of each global tangent index ("E0.rot.x", "a.d1", "u0[3]", ...).
  std::vector<std::string> names() const;
  // Offset and size of a block by name: "E0.rot", "E0.t", "E0", "r", "a", "p", "Eac",
  // "kinematics" (E0 to Eac), "f", "k", "delta", "u0", "v0", "flex" (every channel) and
  // "flex.<channel>" ("flex.rot.x", "flex.focal", ...); size 0 when the block is absent.
  std::pair<int, int> block(const std::string& name) const;
  // Global mask with the named blocks fixed.
  std::vector<bool> mask(const std::vector<std::string>& fixed_blocks) const;

  // Focal length (the focal law's, before the flex focal change) and principal point of
  // view j at the current state.
  double focal(const ChainView& v) const;
  Eigen::Vector2d principal_point(int j) const;
  // The flex correction of view j at the current state (zero without flex terms), and the
  // flex basis values at view j.
  FlexValues flex_values(int j) const;
  const std::vector<double>& flex_basis(int j) const { return flex_basis_[j]; }
  // K = [[fx, s, u0], [0, fy, v0], [0, 0, 1]] of view j (flex terms included).
  Mat3 intrinsics(int j) const;

 private:
  const ChainData* data_;
  ChainConfig cfg_;
  ChainState state_, saved_;
  int n_global_ = 0, off_focal_ = 0, off_u_ = 0, off_v_ = 0, nu_ = 0, nv_ = 0;
  int off_flex_ = 0, n_flex_ = 0;
  std::array<int, kFlexChannels> off_channel_{};
  std::vector<std::vector<double>> flex_basis_;  // per view
};

}  // namespace carm::fit
