// Projection uncertainty: the parameter covariance propagated to pixels through the
// chain's analytic Jacobian, on a lattice of points around the isocentre, inside and beyond
// the calibrated orientations. tests/calib/uncertainty_test.cpp checks it against refits.
#include "calib/fit_finish.hpp"

#include <algorithm>
#include <cmath>

namespace carm::fit {

namespace {

// The Jacobian rows of a problem, one 2 x ng global and 2 x nl local block per point.
class JacobianRows final : public solve::ResidualSink {
 public:
  JacobianRows(int ng, int nl) : ng_(ng), nl_(nl) {}
  void add(int, int, const double*, const double* Jg, const double* Jl) override {
    Eigen::MatrixXd g(2, ng_), l = Eigen::MatrixXd::Zero(2, std::max(nl_, 1));
    for (int r = 0; r < 2; ++r) {
      for (int c = 0; c < ng_; ++c) g(r, c) = Jg[r * ng_ + c];
      for (int c = 0; c < nl_; ++c) l(r, c) = Jl[r * nl_ + c];
    }
    G.push_back(g);
    L.push_back(l);
  }
  std::vector<Eigen::MatrixXd> G, L;

 private:
  int ng_, nl_;
};

// The calibrated view nearest to (alpha, beta) in angle.
int nearest_view(const ChainData& d, double alpha_deg, double beta_deg) {
  int near = 0;
  double best = 1e300;
  for (std::size_t j = 0; j < d.views.size(); ++j) {
    const double e = std::hypot(d.views[j].alpha_deg - alpha_deg, d.views[j].beta_deg - beta_deg);
    if (e < best) {
      best = e;
      near = static_cast<int>(j);
    }
  }
  return near;
}

}  // namespace

std::vector<UncertaintyRow> projection_uncertainty(const ChainProblem& p,
                                                   const solve::Covariance& cov, double sid) {
  // How far beyond the calibrated range the grid reaches, on each side.
  constexpr double kBeyondDeg = 15;
  const ChainData& d = p.data();
  const int ng = p.global_dim(), nl = p.local_dim();
  std::vector<Ray> rays;
  for (std::size_t j = 0; j < d.views.size(); ++j)
    rays.push_back(central_ray(camera_of(p, static_cast<int>(j))));
  const std::vector<Vec3> lattice = lattice_around(rays_centre(rays), 100.0, 5);
  const ViewRange vr = view_range(d);
  std::vector<ViewKey> keys;
  for (const ChainView& v : d.views) keys.push_back({v.alpha_deg, v.beta_deg, v.sid_mm});
  AnglePoly fu = poly_frame(keys, p.config().deg_u), fv = poly_frame(keys, p.config().deg_v);

  const double as[5] = {vr.alpha_min - kBeyondDeg, vr.alpha_min, 0.5 * (vr.alpha_min + vr.alpha_max),
                        vr.alpha_max, vr.alpha_max + kBeyondDeg};
  const double bs[5] = {vr.beta_min - kBeyondDeg, vr.beta_min, 0.5 * (vr.beta_min + vr.beta_max),
                        vr.beta_max, vr.beta_max + kBeyondDeg};
  std::vector<UncertaintyRow> rows;
  for (double a : as)
    for (double b : bs) {
      // A one-view problem at (a, b) over the lattice, at the fitted state.
      ChainData u;
      ChainView v;
      v.alpha_deg = a;
      v.beta_deg = b;
      v.sid_mm = sid;
      v.basis_u = fu.basis(a, b);
      v.basis_v = fv.basis(a, b);
      v.end = static_cast<int>(lattice.size());
      u.views.push_back(v);
      u.X = lattice;
      u.uv.assign(lattice.size(), Eigen::Vector2d::Zero());
      u.point_id.assign(lattice.size(), 0);
      ChainState st = p.state();
      const int near = nl == 2 ? nearest_view(d, a, b) : 0;
      if (nl == 2) st.pp = {p.state().pp[near]};
      ChainProblem up(&u, p.config(), st);
      JacobianRows jr(ng, nl);
      up.evaluate(true, jr);

      UncertaintyRow row;
      row.alpha_deg = a;
      row.beta_deg = b;
      row.sid_mm = sid;
      row.inside_domain = a >= vr.alpha_min && a <= vr.alpha_max && b >= vr.beta_min && b <= vr.beta_max;
      double ss = 0;
      for (std::size_t i = 0; i < jr.G.size(); ++i) {
        Eigen::Matrix2d S = jr.G[i] * cov.global * jr.G[i].transpose();
        if (nl == 2) {
          const Eigen::Matrix2d X = jr.G[i] * cov.cross[near] * jr.L[i].transpose();
          S += X + X.transpose() + jr.L[i] * cov.local[near] * jr.L[i].transpose();
        }
        const double s1 = std::sqrt(std::max(0.0, S.trace()));
        ss += s1 * s1;
        row.max_px = std::max(row.max_px, s1);
      }
      row.rms_px = jr.G.empty() ? 0 : std::sqrt(ss / jr.G.size());
      rows.push_back(row);
    }
  return rows;
}

}  // namespace carm::fit
