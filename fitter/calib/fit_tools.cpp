#include "calib/fit_tools.hpp"

#include "init/initialize.hpp"
#include "init/input_checks.hpp"
#include "util/decimals.hpp"  // significant

#include <Eigen/Eigenvalues>
#include <Eigen/QR>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <ctime>
#include <limits>
#include <numeric>
#include <random>

namespace carm::fit {

namespace {

class ResidualCollector final : public solve::ResidualSink {
 public:
  explicit ResidualCollector(int n) : r(n, Eigen::Vector2d::Zero()) {}
  void add(int point, int, const double* res, const double*, const double*) override {
    r[point] = Eigen::Vector2d(res[0], res[1]);
  }
  std::vector<Eigen::Vector2d> r;
};

double median(std::vector<double> v) {
  if (v.empty()) return 0;
  const std::size_t m = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + m, v.end());
  return v[m];
}

}  // namespace

AnglePoly poly_frame(const std::vector<ViewKey>& views, int degree) {
  AnglePoly p;
  p.degree = degree;
  double amin = 1e300, amax = -1e300, bmin = 1e300, bmax = -1e300;
  for (const ViewKey& v : views) {
    amin = std::min(amin, v.alpha_deg);
    amax = std::max(amax, v.alpha_deg);
    bmin = std::min(bmin, v.beta_deg);
    bmax = std::max(bmax, v.beta_deg);
  }
  if (views.empty()) amin = amax = bmin = bmax = 0;
  p.alpha_c = 0.5 * (amin + amax);
  p.beta_c = 0.5 * (bmin + bmax);
  p.alpha_s = amax - amin > 1.0 ? 0.5 * (amax - amin) : 30.0;
  p.beta_s = bmax - bmin > 1.0 ? 0.5 * (bmax - bmin) : 30.0;
  p.coef.assign(AnglePoly::term_count(degree), 0.0);
  return p;
}

ChainData build_chain_data(const Dataset& data, const std::vector<int>& view_indices,
                           const AnglePoly& frame, int deg_u, int deg_v) {
  ChainData d;
  AnglePoly fu = frame, fv = frame;
  fu.degree = deg_u;
  fv.degree = deg_v;
  for (int idx : view_indices) {
    const DatasetView& dv = data.views[idx];
    ChainView v;
    v.alpha_deg = dv.alpha_deg;
    v.beta_deg = dv.beta_deg;
    v.sid_mm = dv.sid_mm;
    v.dataset_index = idx;
    v.begin = static_cast<int>(d.X.size());
    for (const ImagePoint& p : dv.points) {
      const auto it = data.phantom.find(p.id);
      if (it == data.phantom.end()) continue;
      d.X.push_back(it->second);
      d.uv.emplace_back(p.u, p.v);
      d.point_id.push_back(p.id);
    }
    v.end = static_cast<int>(d.X.size());
    v.basis_u = fu.basis(v.alpha_deg, v.beta_deg);
    v.basis_v = fv.basis(v.alpha_deg, v.beta_deg);
    d.views.push_back(std::move(v));
  }
  return d;
}

std::vector<std::pair<double, int>> sid_groups(const Dataset& d, const std::vector<int>& views,
                                               const Tolerances& tol) {
  std::vector<std::pair<double, int>> out;
  for (int i : views) {
    const double sid = d.views[i].sid_mm;
    bool found = false;
    for (auto& s : out)
      if (std::fabs(s.first - sid) <= tol.same_sid_mm) {
        ++s.second;
        found = true;
      }
    if (!found) out.push_back({sid, 1});
  }
  return out;
}

std::vector<int> usable_motion_views(const Dataset& d, double sid, bool any_sid,
                                     const Tolerances& tol) {
  std::vector<int> out;
  for (std::size_t i = 0; i < d.views.size(); ++i) {
    const DatasetView& v = d.views[i];
    if (v.setup != Setup::Motion) continue;
    if (!any_sid && std::fabs(v.sid_mm - sid) > tol.same_sid_mm) continue;
    int known = 0;
    for (const ImagePoint& p : v.points) known += d.phantom.count(p.id) ? 1 : 0;
    if (known >= tol.min_points_per_view && degenerate_view_reason(d, static_cast<int>(i)).empty())
      out.push_back(static_cast<int>(i));
  }
  return out;
}

std::vector<int> orientation_folds(int n_views, int folds, std::uint32_t seed) {
  std::vector<int> order(n_views);
  std::iota(order.begin(), order.end(), 0);
  std::mt19937 rng(seed);
  std::shuffle(order.begin(), order.end(), rng);
  folds = std::max(1, std::min(folds, n_views));
  std::vector<int> fold(n_views);
  for (int i = 0; i < n_views; ++i) fold[order[i]] = i % folds;
  return fold;
}

ChainData chain_subset(const ChainData& d, const std::vector<int>& keep,
                       const std::vector<bool>& mask, std::vector<bool>* mask_out,
                       int max_points_per_view) {
  ChainData out;
  mask_out->clear();
  for (int j : keep) {
    ChainView v = d.views[j];
    v.begin = static_cast<int>(out.X.size());
    std::vector<int> pts;
    for (int i = d.views[j].begin; i < d.views[j].end; ++i)
      if (max_points_per_view <= 0 || mask.empty() || mask[i]) pts.push_back(i);
    if (max_points_per_view > 0 && static_cast<int>(pts.size()) > max_points_per_view) {
      std::vector<int> spread;
      for (int k = 0; k < max_points_per_view; ++k)
        spread.push_back(pts[static_cast<std::size_t>(k) * pts.size() / max_points_per_view]);
      pts = spread;
    }
    for (int i : pts) {
      out.X.push_back(d.X[i]);
      out.uv.push_back(d.uv[i]);
      out.point_id.push_back(d.point_id[i]);
      mask_out->push_back(mask.empty() || mask[i]);
    }
    v.end = static_cast<int>(out.X.size());
    out.views.push_back(v);
  }
  return out;
}

std::vector<Eigen::Vector2d> residuals(const solve::BlockProblem& p) {
  ResidualCollector c(p.point_count());
  p.evaluate(false, c);
  return c.r;
}

double hold_undetermined(const ChainProblem& p, const solve::SolveOptions& so_in,
                         std::vector<bool>* fixed, std::vector<HeldParam>* held,
                         const std::string& design, double threshold, bool flex_first) {
  const std::vector<std::string> names = p.names();
  const int ng = p.global_dim();
  std::vector<int> pref;
  if (flex_first) {  // translations (a planar board confuses them with rotations) first
    for (int pass = 0; pass < 2; ++pass)
      for (int c = kFlexChannels - 1; c >= 0; --c) {
        if ((c >= kFlexTX && c <= kFlexTZ) != (pass == 0)) continue;
        const auto [off, n] = p.block(std::string("flex.") + flex_channel_name(c));
        for (int t = n - 1; t >= 0; --t) pref.push_back(off + t);  // highest order first
      }
  }
  // r, Eac's rotation, a's two directions, p's two offsets, delta, k: each block's first
  // `count` indices in the layout (a block the model lacks has none).
  const std::pair<const char*, int> singles[] = {{"r", 1}, {"Eac", 3}, {"a", 2}, {"p", 2},
                                                 {"delta", 1}, {"k", 1}};
  for (const auto& [name, count] : singles) {
    const auto [off, n] = p.block(name);
    for (int t = 0; t < std::min(count, n); ++t) pref.push_back(off + t);
  }
  const auto [off_u, nu] = p.block("u0");
  const auto [off_v, nv] = p.block("v0");
  for (int i = ng - 1; i >= 0; --i)  // polynomial terms, highest order first
    if ((i >= off_u && i < off_u + nu) || (i >= off_v && i < off_v + nv)) pref.push_back(i);
  solve::SolveOptions so = so_in;
  so.global_fixed = *fixed;
  const solve::NormalEquations ne = solve::accumulate(p, so);
  double min_rel = 1.0;
  for (int round = 0; round < ng; ++round) {
    so.global_fixed = *fixed;
    const Eigen::MatrixXd S = solve::schur_complement(ne, so);
    std::vector<int> freei;
    for (int i = 0; i < ng; ++i)
      if (!(*fixed)[i]) freei.push_back(i);
    const int nf = static_cast<int>(freei.size());
    if (nf == 0) return 1.0;
    double dmax = 0;
    for (int i : freei) dmax = std::max(dmax, S(i, i));
    // An exactly (or numerically) zero column: the residuals do not depend on it at all.
    int zero_col = -1;
    for (int i : freei)
      if (!(S(i, i) > 1e-20 * dmax)) {
        zero_col = i;
        break;
      }
    int pick = -1;
    double rel = 0;
    if (zero_col >= 0) {
      pick = zero_col;
      rel = 0;
    } else {
      Eigen::MatrixXd C(nf, nf);
      for (int a = 0; a < nf; ++a)
        for (int b = 0; b < nf; ++b)
          C(a, b) = S(freei[a], freei[b]) / std::sqrt(S(freei[a], freei[a]) * S(freei[b], freei[b]));
      Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(C);
      const Eigen::VectorXd ev = es.eigenvalues();
      rel = ev(0) / ev(nf - 1);
      min_rel = rel;
      if (rel >= threshold) return rel;
      // Weight of each free parameter in the undetermined subspace.
      Eigen::VectorXd w = Eigen::VectorXd::Zero(nf);
      for (int e = 0; e < nf; ++e)
        if (ev(e) / ev(nf - 1) < threshold)
          w += es.eigenvectors().col(e).cwiseAbs2();
      for (int i : pref) {
        const auto it = std::find(freei.begin(), freei.end(), i);
        if (it == freei.end()) continue;
        if (w(it - freei.begin()) > 0.01) {
          pick = i;
          break;
        }
      }
      if (pick < 0) {
        int best = 0;
        w.maxCoeff(&best);
        pick = freei[best];
      }
    }
    (*fixed)[pick] = true;
    HeldParam h;
    h.index = pick;
    h.name = names[pick];
    h.why = design + (zero_col >= 0 ? "the residuals do not depend on " + names[pick]
                                    : "the column-scaled normal matrix has relative "
                                      "eigenvalue " + significant(rel, 2) + " < " +
                                      significant(threshold, 2) +
                                      " along a direction that involves " + names[pick]);
    held->push_back(h);
  }
  return min_rel;
}

solve::SolveOptions FitContext::solve_options(const Fit& fit) const {
  solve::SolveOptions so;
  so.max_iterations = opt_.max_iterations;
  so.huber_px = opt_.huber_px;
  so.global_fixed = fit.fixed;
  so.active = fit.active;
  so.on_iteration = [this](int it, double cost, double rms, double lambda, double step) {
    if (!quiet_) const_cast<FitContext*>(this)->log_.push_back({stage_, it, cost, rms, lambda, step});
  };
  return so;
}

std::string FitContext::design_words(const ChainData& d) const {
  double amin = 1e300, amax = -1e300, bmin = 1e300, bmax = -1e300;
  for (const ChainView& v : d.views) {
    amin = std::min(amin, v.alpha_deg);
    amax = std::max(amax, v.alpha_deg);
    bmin = std::min(bmin, v.beta_deg);
    bmax = std::max(bmax, v.beta_deg);
  }
  const double still = opt_.tolerances.min_axis_step_deg;
  std::string s;
  if (bmax - bmin < still)
    s += "beta never changes (" + decimals(bmin, 1) +
         " deg in every view), so r and the split of the fixed rotation between E0 and Eac "
         "are not determined; ";
  if (amax - amin < still)
    s += "alpha never changes (" + decimals(amin, 1) +
         " deg in every view), so the alpha axis (a, p) is not determined; ";
  return s;
}

void FitContext::robust_fit(Fit* fit, const std::vector<std::vector<std::string>>& stages,
                            const std::vector<std::string>& always_fixed,
                            const std::string& name, bool check_identifiability) {
  const int n = static_cast<int>(fit->data.X.size());
  if (fit->active.size() != static_cast<std::size_t>(n)) fit->active.assign(n, true);
  ChainProblem prob(&fit->data, fit->cfg, fit->state);
  const std::vector<bool> base = prob.mask(always_fixed);
  auto merged = [&](const std::vector<std::string>& extra) {
    std::vector<bool> m = prob.mask(extra);
    for (std::size_t i = 0; i < m.size(); ++i)
      m[i] = m[i] || base[i] || (fit->fixed.size() == m.size() && fit->fixed[i]);
    return m;
  };
  if (check_identifiability) {
    std::vector<bool> m = merged({});
    solve::SolveOptions so = solve_options(*fit);
    hold_undetermined(prob, so, &m, &fit->held, design_words(fit->data));
    fit->fixed = m;
  } else {
    fit->fixed = merged({});
  }
  for (std::size_t s = 0; s < stages.size(); ++s) {
    stage_ = name + (s + 1 < stages.size() ? ".stage" + std::to_string(s + 1) : "");
    Fit tmp = *fit;
    tmp.fixed = merged(stages[s]);
    for (std::size_t i = 0; i < tmp.fixed.size(); ++i) tmp.fixed[i] = tmp.fixed[i] || fit->fixed[i];
    fit->summary = solve::solve(prob, solve_options(tmp));
  }
  stage_ = name;
  // Rejection rounds: robust sigma from the MAD of the residual components.
  for (int round = 0; round < 4; ++round) {
    const std::vector<Eigen::Vector2d> r = residuals(prob);
    std::vector<double> comp;
    for (int i = 0; i < n; ++i)
      if (fit->active[i]) {
        comp.push_back(r[i].x());
        comp.push_back(r[i].y());
      }
    const double med = median(comp);
    for (double& c : comp) c = std::fabs(c - med);
    const double sigma = std::max(1.4826 * median(comp), 1e-6);
    int newly = 0;
    for (int i = 0; i < n; ++i)
      if (fit->active[i] && r[i].norm() > opt_.reject_sigmas * sigma) {
        fit->active[i] = false;
        ++newly;
      }
    if (newly == 0) break;
    stage_ = name + ".refit" + std::to_string(round + 1);
    fit->summary = solve::solve(prob, solve_options(*fit));
  }
  fit->state = prob.state();
  if (!fit->summary.converged && !quiet_)
    note(name + ": the solver stopped after " + std::to_string(fit->summary.iterations) +
         " iterations without meeting its tolerance (" + fit->summary.stop_reason +
         "); raise FitOptions::max_iterations");
}

void FitContext::cross_validate(const Fit& m1, int* du_out, int* dv_out,
                                std::vector<double>* cu_out, std::vector<double>* cv_out,
                                const AnglePoly& frame) {
  // Kinematics and f fixed at the M1 fit: u - f X/Z is then linear in the coefficients.
  ChainState s = m1.state;
  for (auto& pp : s.pp) pp.setZero();
  ChainProblem prob(&m1.data, m1.cfg, s);
  const std::vector<Eigen::Vector2d> r = residuals(prob);
  const int nv = static_cast<int>(m1.data.views.size());
  std::vector<std::vector<Eigen::Vector2d>> targets(nv);
  std::vector<Eigen::Vector2d> mean(nv, Eigen::Vector2d::Zero());
  std::vector<double> count(nv, 0);
  for (int j = 0; j < nv; ++j) {
    const ChainView& v = m1.data.views[j];
    for (int i = v.begin; i < v.end; ++i)
      if (m1.active[i]) {
        targets[j].push_back(-r[i]);
        mean[j] += -r[i];
        count[j] += 1;
      }
    if (count[j] > 0) mean[j] /= count[j];
  }
  const int folds = std::min(opt_.cv_folds, nv);
  const std::vector<int> fold = orientation_folds(nv, folds, opt_.seed);

  auto fit_poly = [&](int deg, int comp, const std::vector<int>& use) {
    AnglePoly p = frame;
    p.degree = deg;
    const int nt = AnglePoly::term_count(deg);
    Eigen::MatrixXd A(use.size(), nt);
    Eigen::VectorXd b(use.size());
    for (std::size_t k = 0; k < use.size(); ++k) {
      const int j = use[k];
      const std::vector<double> bs = p.basis(m1.data.views[j].alpha_deg, m1.data.views[j].beta_deg);
      const double w = std::sqrt(count[j]);
      for (int t = 0; t < nt; ++t) A(k, t) = w * bs[t];
      b(k) = w * mean[j](comp);
    }
    const Eigen::VectorXd c = A.completeOrthogonalDecomposition().solve(b);
    return std::vector<double>(c.data(), c.data() + nt);
  };
  auto eval = [&](const std::vector<double>& c, int deg, int j) {
    AnglePoly p = frame;
    p.degree = deg;
    p.coef = c;
    return p.eval(m1.data.views[j].alpha_deg, m1.data.views[j].beta_deg);
  };

  double best = std::numeric_limits<double>::infinity();
  int bu = 0, bv = 0;
  for (int du = 0; du <= opt_.max_degree; ++du)
    for (int dv = 0; dv <= opt_.max_degree; ++dv) {
      if (opt_.deg_u >= 0 && du != opt_.deg_u) continue;
      if (opt_.deg_v >= 0 && dv != opt_.deg_v) continue;
      const int nt = std::max(AnglePoly::term_count(du), AnglePoly::term_count(dv));
      double sum = 0, sum2 = 0;
      long cnt = 0;
      bool ok = true;
      for (int f = 0; f < folds && ok; ++f) {
        std::vector<int> train, test;
        for (int j = 0; j < nv; ++j) (fold[j] == f ? test : train).push_back(j);
        if (static_cast<int>(train.size()) < nt) {
          ok = false;
          break;
        }
        const std::vector<double> cu = fit_poly(du, 0, train), cvv = fit_poly(dv, 1, train);
        for (int j : test) {
          const Eigen::Vector2d pp(eval(cu, du, j), eval(cvv, dv, j));
          for (const Eigen::Vector2d& t : targets[j]) {
            const double e = (t - pp).norm();
            sum += e;
            sum2 += e * e;
            ++cnt;
          }
        }
      }
      if (!ok || cnt == 0) continue;
      CvRow row;
      row.deg_u = du;
      row.deg_v = dv;
      row.heldout_mean_px = sum / cnt;
      row.heldout_rms_px = std::sqrt(sum2 / cnt);
      cv_rows_.push_back(row);
      // Prefer the simpler model unless the richer one is better by more than 0.5%.
      if (row.heldout_mean_px < best * 0.995) {
        best = row.heldout_mean_px;
        bu = du;
        bv = dv;
      }
    }
  if (cv_rows_.empty()) {
    bu = std::max(opt_.deg_u, 0);
    bv = std::max(opt_.deg_v, 0);
    note("cross-validation impossible (too few orientations): degrees " + std::to_string(bu) +
         ", " + std::to_string(bv) + " used");
  } else {
    note("u0/v0 degrees (" + std::to_string(bu) + ", " + std::to_string(bv) +
         ") chosen by " + std::to_string(folds) + "-fold cross-validation over whole "
         "orientations (held-out mean " + decimals(best, 3) + " px, seed " +
         std::to_string(opt_.seed) + ")");
  }
  std::vector<int> all(nv);
  std::iota(all.begin(), all.end(), 0);
  *du_out = bu;
  *dv_out = bv;
  *cu_out = fit_poly(bu, 0, all);
  *cv_out = fit_poly(bv, 1, all);
}

std::vector<PerViewCamera> FitContext::per_view_fits(const Fit& base, std::vector<bool>* active) {
  std::vector<PerViewCamera> cams;
  const QuietScope quiet(quiet_);  // no iteration log for the per-view fits
  ChainProblem bp(&base.data, base.cfg, base.state);
  active->assign(base.data.X.size(), true);
  for (std::size_t j = 0; j < base.data.views.size(); ++j) {
    const ChainView& v = base.data.views[j];
    Fit f;
    f.data.X.assign(base.data.X.begin() + v.begin, base.data.X.begin() + v.end);
    f.data.uv.assign(base.data.uv.begin() + v.begin, base.data.uv.begin() + v.end);
    f.data.point_id.assign(base.data.point_id.begin() + v.begin,
                           base.data.point_id.begin() + v.end);
    ChainView one = v;
    one.alpha_deg = one.beta_deg = 0;  // T_w_cam = E0: the view's own camera pose
    one.begin = 0;
    one.end = v.end - v.begin;
    f.data.views.push_back(one);
    f.cfg.focal = FocalKind::Fixed;
    f.cfg.pp_per_view = true;
    // The model's camera at the view, flex correction included; a flex model's aspect and
    // skew are held at the model's values as its focal length is (constant flex terms).
    const FlexValues fv = bp.flex_values(static_cast<int>(j));
    const Mat4 T = T_w_cam(base.state.kin, v.alpha_deg, v.beta_deg) * rigid(exp_so3(fv.rot), fv.t);
    f.state.kin.E0_R = T.topLeftCorner<3, 3>();
    f.state.kin.E0_t = T.topRightCorner<3, 1>();
    f.state.kin.Eac = Mat3::Identity();
    f.state.f = bp.focal(v) * (1.0 + fv.focal);
    f.state.pp = {bp.principal_point(static_cast<int>(j))};
    if (base.cfg.has_flex()) {
      f.cfg.flex_basis.kind = FlexBasisKind::Poly;
      f.cfg.flex_basis.order = 0;
      f.cfg.flex_terms[kFlexAspect] = f.cfg.flex_terms[kFlexSkew] = 1;
      f.state.flex[kFlexAspect] = {fv.aspect};
      f.state.flex[kFlexSkew] = {fv.skew};
    }
    f.active.assign(base.active.begin() + v.begin, base.active.begin() + v.end);
    robust_fit(&f, {{}}, {"r", "a", "p", "Eac", "f", "flex"}, "per-view", false);
    for (int i = 0; i < one.end; ++i) (*active)[v.begin + i] = f.active[i];
    PerViewCamera c;
    c.f = f.state.f;
    c.u0 = f.state.pp[0].x();
    c.v0 = f.state.pp[0].y();
    c.R = f.state.kin.E0_R.transpose();
    c.t = -c.R * f.state.kin.E0_t;
    c.aspect = fv.aspect;
    c.skew = fv.skew;
    cams.push_back(c);
  }
  return cams;
}

}  // namespace carm::fit
