#include "solve/block_lm.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <limits>

namespace carm::fit::solve {

namespace {

using RowMat = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

// Huber IRLS weight and loss of one point whose residual norm is e.
inline void huber(double e2, double delta, double* w, double* rho) {
  if (delta <= 0 || e2 <= delta * delta) {
    *w = 1.0;
    *rho = 0.5 * e2;
  } else {
    const double e = std::sqrt(e2);
    *w = delta / e;
    *rho = delta * (e - 0.5 * delta);
  }
}

// One point's rank-2 update of the packed upper triangle of the free block (column-major,
// row <= col) and of its gradient: g0, g1 the two Jacobian rows over the nf free columns.
// On x86-64 it is also built for AVX2 and chosen at load time where the CPU has it: wider
// lanes over the same per-entry sums (no FMA, so the same bits as the baseline build).
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__)
__attribute__((target_clones("avx2", "default")))
#endif
void rank2_update(double* U, double* gg, const double* g0, const double* g1, int nf, double w,
                  double r0, double r1) {
  for (int c = 0; c < nf; ++c) {
    const double a0 = w * g0[c], a1 = w * g1[c];
    double* col = U + static_cast<std::ptrdiff_t>(c) * nf;
    for (int i = 0; i <= c; ++i) col[i] += a0 * g0[i] + a1 * g1[i];
    gg[c] += a0 * r0 + a1 * r1;
  }
}

class NormalSink final : public ResidualSink {
 public:
  NormalSink(const BlockProblem& p, const SolveOptions& opt, NormalEquations* ne, bool jac)
      : opt_(opt), ne_(ne), jac_(jac), ng_(p.global_dim()), nl_(p.local_dim()),
        groups_(p.group_count()) {
    if (!jac_) return;
    // Only the free global columns are accumulated, packed: a staged solve that frees 6 of
    // 15 parameters then costs a sixth of the full update.
    for (int i = 0; i < ng_; ++i)
      if (opt.global_fixed.empty() || !opt.global_fixed[i]) free_.push_back(i);
    nf_ = static_cast<int>(free_.size());
    Uc_.assign(static_cast<std::size_t>(nf_) * nf_, 0.0);
    gc_.assign(2 * static_cast<std::size_t>(nf_), 0.0);
    ggc_.assign(nf_, 0.0);
    // Each group's W, V, gl in one packed row of plain doubles (unpacked by finish()):
    // the per-point update then touches contiguous memory, not three Eigen objects.
    stride_ = static_cast<std::size_t>(nf_ + nl_ + 1) * nl_;
    local_.assign(stride_ * groups_, 0.0);
  }
  void add(int point, int group, const double* r, const double* Jg,
           const double* Jl) override {
    if (!opt_.active.empty() && !opt_.active[point]) return;
    const double e2 = r[0] * r[0] + r[1] * r[1];
    double w = 1, rho = 0;
    huber(e2, opt_.huber_px, &w, &rho);
    ne_->cost += rho;
    ne_->ssr += w * e2;
    ne_->n_residuals += 2;
    unweighted_ssr += e2;
    if (!jac_) return;
    // Plain loops over packed columns: Eigen's dynamic-size products of these 2 x 15
    // blocks go through the general GEMM path (blocking, temporaries), much slower here.
    double* g0 = gc_.data();
    double* g1 = g0 + nf_;
    for (int k = 0; k < nf_; ++k) {
      g0[k] = Jg[free_[k]];
      g1[k] = Jg[ng_ + free_[k]];
    }
    rank2_update(Uc_.data(), ggc_.data(), g0, g1, nf_, w, r[0], r[1]);
    if (nl_ == 2)  // per-view principal points: the local loops unrolled
      add_local<2>(group, w, r, Jl);
    else if (nl_ > 0)
      add_local<0>(group, w, r, Jl);
  }
  // Unpacks the free block into U (upper triangle), gg and the groups' W, V, gl.
  void finish() {
    if (!jac_) return;
    ne_->U.setZero(ng_, ng_);
    ne_->gg.setZero(ng_);
    for (int c = 0; c < nf_; ++c) {
      ne_->gg[free_[c]] = ggc_[c];
      for (int i = 0; i <= c; ++i) ne_->U(free_[i], free_[c]) = Uc_[static_cast<std::size_t>(c) * nf_ + i];
    }
    ne_->W.assign(groups_, Eigen::MatrixXd::Zero(ng_, nl_));
    ne_->V.assign(groups_, Eigen::MatrixXd::Zero(nl_, nl_));
    ne_->gl.assign(groups_, Eigen::VectorXd::Zero(nl_));
    if (nl_ == 0) return;
    for (int j = 0; j < groups_; ++j) {
      const double* Wp = local_.data() + stride_ * j;
      const double* Vp = Wp + static_cast<std::size_t>(nf_) * nl_;
      const double* gp = Vp + static_cast<std::size_t>(nl_) * nl_;
      for (int k = 0; k < nl_; ++k) {
        for (int c = 0; c < nf_; ++c) ne_->W[j](free_[c], k) = Wp[k * nf_ + c];
        for (int k2 = 0; k2 < nl_; ++k2) ne_->V[j](k2, k) = Vp[k * nl_ + k2];
        ne_->gl[j][k] = gp[k];
      }
    }
  }
  double unweighted_ssr = 0;

 private:
  // One point's share of its group's W (free globals x local), V and gl; NL > 0 fixes the
  // local dimension at compile time (0: nl_). The same sums in the same order either way.
  template <int NL>
  void add_local(int group, double w, const double* r, const double* Jl) {
    const int nl = NL > 0 ? NL : nl_;
    const double* g0 = gc_.data();
    const double* g1 = g0 + nf_;
    const double* l0 = Jl;
    const double* l1 = Jl + nl;
    double* Wp = local_.data() + stride_ * group;
    double* Vp = Wp + static_cast<std::size_t>(nf_) * nl;
    double* gp = Vp + static_cast<std::size_t>(nl) * nl;
    for (int k = 0; k < nl; ++k) {
      const double b0 = w * l0[k], b1 = w * l1[k];
      double* Wk = Wp + static_cast<std::ptrdiff_t>(k) * nf_;
      for (int c = 0; c < nf_; ++c) Wk[c] += b0 * g0[c] + b1 * g1[c];
      for (int k2 = 0; k2 < nl; ++k2) Vp[k * nl + k2] += b0 * l0[k2] + b1 * l1[k2];
      gp[k] += b0 * r[0] + b1 * r[1];
    }
  }

  const SolveOptions& opt_;
  NormalEquations* ne_;
  bool jac_;
  int ng_, nl_, groups_, nf_ = 0;
  std::size_t stride_ = 0;
  std::vector<int> free_;
  std::vector<double> Uc_, gc_, ggc_, local_;
};

bool is_fixed(const std::vector<bool>& mask, int i) {
  return !mask.empty() && mask[static_cast<std::size_t>(i)];
}

// The problem's prior residuals into the cost and, with the Jacobian, into U and gg (free
// columns, upper triangle).
void add_prior(const BlockProblem& p, const SolveOptions& opt, NormalEquations* ne, bool jac) {
  const int np = p.prior_count(), ng = p.global_dim();
  if (np == 0) return;
  std::vector<double> r(np), J(static_cast<std::size_t>(np) * ng, 0.0);
  p.prior(r.data(), J.data());
  for (int k = 0; k < np; ++k) ne->cost += 0.5 * r[k] * r[k];
  if (!jac) return;
  for (int k = 0; k < np; ++k) {
    const double* row = J.data() + static_cast<std::size_t>(k) * ng;
    for (int c = 0; c < ng; ++c) {
      if (row[c] == 0.0 || is_fixed(opt.global_fixed, c)) continue;
      ne->gg[c] += row[c] * r[k];
      for (int i = 0; i <= c; ++i)
        if (!is_fixed(opt.global_fixed, i)) ne->U(i, c) += row[i] * row[c];
    }
  }
}

int free_count(const BlockProblem& p, const SolveOptions& opt) {
  int n = 0;
  for (int i = 0; i < p.global_dim(); ++i) n += !is_fixed(opt.global_fixed, i);
  int nl = 0;
  for (int i = 0; i < p.local_dim(); ++i) nl += !is_fixed(opt.local_fixed, i);
  return n + nl * p.group_count();
}

// Replaces fixed rows and columns by the identity and zeroes their gradient.
void apply_mask(Eigen::MatrixXd& A, Eigen::VectorXd& g, const std::vector<bool>& mask) {
  for (int i = 0; i < A.rows(); ++i) {
    if (!is_fixed(mask, i)) continue;
    A.row(i).setZero();
    A.col(i).setZero();
    A(i, i) = 1.0;
    g(i) = 0.0;
  }
}

// Group j's local block V and coupling W with the fixed locals masked out (V gets identity
// rows, W zero columns), as the Schur complement and the covariance both need them.
void masked_local_block(const NormalEquations& ne, int j, const SolveOptions& opt,
                        Eigen::MatrixXd* V, Eigen::MatrixXd* W) {
  *V = ne.V[static_cast<std::size_t>(j)];
  *W = ne.W[static_cast<std::size_t>(j)];
  Eigen::VectorXd unused = Eigen::VectorXd::Zero(V->rows());
  apply_mask(*V, unused, opt.local_fixed);
  for (int i = 0; i < V->rows(); ++i)
    if (is_fixed(opt.local_fixed, i)) W->col(i).setZero();
}

struct Step {
  Eigen::VectorXd dg, dl;
  bool ok = false;
};

// Solves the damped normal equations (H + lambda diag(H)) d = -g by eliminating the locals.
Step damped_step(const NormalEquations& ne, const SolveOptions& opt, double lambda) {
  const int ng = static_cast<int>(ne.U.rows());
  const int groups = static_cast<int>(ne.W.size());
  const int nl = groups > 0 ? static_cast<int>(ne.V[0].rows()) : 0;
  Step s;
  Eigen::MatrixXd S = ne.U.selfadjointView<Eigen::Upper>();
  Eigen::VectorXd b = ne.gg;
  apply_mask(S, b, opt.global_fixed);
  for (int i = 0; i < ng; ++i) S(i, i) += lambda * std::max(S(i, i), 1e-12);
  std::vector<Eigen::MatrixXd> Vinv(nl > 0 ? groups : 0);
  std::vector<Eigen::VectorXd> glm(nl > 0 ? groups : 0);
  for (int j = 0; j < groups && nl > 0; ++j) {
    Eigen::MatrixXd V = ne.V[j];
    Eigen::MatrixXd W = ne.W[j];
    glm[j] = ne.gl[j];
    apply_mask(V, glm[j], opt.local_fixed);
    for (int i = 0; i < nl; ++i) {
      if (is_fixed(opt.local_fixed, i)) W.col(i).setZero();
      V(i, i) += lambda * std::max(V(i, i), 1e-12);
    }
    for (int i = 0; i < ng; ++i)
      if (is_fixed(opt.global_fixed, i)) W.row(i).setZero();
    Eigen::LDLT<Eigen::MatrixXd> ldlt(V);
    if (ldlt.info() != Eigen::Success) return s;
    Vinv[j] = ldlt.solve(Eigen::MatrixXd::Identity(nl, nl));
    const Eigen::MatrixXd WV = W * Vinv[j];
    S.noalias() -= WV * W.transpose();
    b.noalias() -= WV * glm[j];
  }
  Eigen::LDLT<Eigen::MatrixXd> ldlt(S);
  if (ldlt.info() != Eigen::Success) return s;
  s.dg = -ldlt.solve(b);
  if (!s.dg.allFinite()) return s;
  for (int i = 0; i < ng; ++i)
    if (is_fixed(opt.global_fixed, i)) s.dg(i) = 0;
  s.dl.setZero(static_cast<Eigen::Index>(groups) * nl);
  for (int j = 0; j < groups && nl > 0; ++j) {
    Eigen::MatrixXd W = ne.W[j];
    for (int i = 0; i < ng; ++i)
      if (is_fixed(opt.global_fixed, i)) W.row(i).setZero();
    for (int i = 0; i < nl; ++i)
      if (is_fixed(opt.local_fixed, i)) W.col(i).setZero();
    Eigen::VectorXd d = -Vinv[j] * (glm[j] + W.transpose() * s.dg);
    for (int i = 0; i < nl; ++i)
      if (is_fixed(opt.local_fixed, i)) d(i) = 0;
    s.dl.segment(static_cast<Eigen::Index>(j) * nl, nl) = d;
  }
  s.ok = s.dl.allFinite();
  return s;
}

// Quadratic model decrease -d.g - 0.5 d.H d, with the undamped H.
double predicted_decrease(const NormalEquations& ne, const Step& s) {
  const Eigen::MatrixXd U = ne.U.selfadjointView<Eigen::Upper>();
  double q = s.dg.dot(ne.gg) + 0.5 * s.dg.dot(U * s.dg);
  const int groups = static_cast<int>(ne.W.size());
  const int nl = groups > 0 ? static_cast<int>(ne.V[0].rows()) : 0;
  for (int j = 0; j < groups && nl > 0; ++j) {
    const Eigen::VectorXd dl = s.dl.segment(static_cast<Eigen::Index>(j) * nl, nl);
    q += dl.dot(ne.gl[j]) + s.dg.dot(ne.W[j] * dl) + 0.5 * dl.dot(ne.V[j] * dl);
  }
  return -q;
}

}  // namespace

NormalEquations accumulate(const BlockProblem& problem, const SolveOptions& opt) {
  NormalEquations ne;
  NormalSink sink(problem, opt, &ne, true);
  problem.evaluate(true, sink);
  sink.finish();
  add_prior(problem, opt, &ne, true);
  return ne;
}

Eigen::MatrixXd schur_complement(const NormalEquations& ne, const SolveOptions& opt) {
  const int ng = static_cast<int>(ne.U.rows());
  Eigen::MatrixXd S = ne.U.selfadjointView<Eigen::Upper>();
  const int groups = static_cast<int>(ne.W.size());
  const int nl = groups > 0 ? static_cast<int>(ne.V[0].rows()) : 0;
  for (int j = 0; j < groups && nl > 0; ++j) {
    Eigen::MatrixXd V, W;
    masked_local_block(ne, j, opt, &V, &W);
    Eigen::LDLT<Eigen::MatrixXd> ldlt(V);
    S.noalias() -= W * ldlt.solve(W.transpose());
  }
  for (int i = 0; i < ng; ++i) {
    if (!is_fixed(opt.global_fixed, i)) continue;
    S.row(i).setZero();
    S.col(i).setZero();
  }
  return S;
}

SolveSummary solve(BlockProblem& problem, const SolveOptions& opt) {
  SolveSummary sum;
  double lambda = opt.initial_lambda, nu = 2.0;
  NormalEquations ne = accumulate(problem, opt);
  sum.initial_cost = ne.cost;
  double cost = ne.cost;
  int it = 0;
  sum.stop_reason = "max_iterations";
  for (; it < opt.max_iterations; ++it) {
    bool accepted = false;
    double step_norm = 0;
    for (int tries = 0; tries < 30 && !accepted; ++tries) {
      const Step s = damped_step(ne, opt, lambda);
      if (!s.ok) {
        lambda *= nu;
        nu *= 2;
        continue;
      }
      const double pred = predicted_decrease(ne, s);
      // Converged: even the model's best step would gain nothing measurable.
      if (lambda <= opt.initial_lambda * 10 && pred <= opt.cost_tol * cost) {
        sum.converged = true;
        sum.stop_reason = "predicted_decrease";
        break;
      }
      problem.save();
      problem.plus(s.dg.data(), s.dl.data());
      NormalEquations trial;
      NormalSink vs(problem, opt, &trial, false);
      problem.evaluate(false, vs);
      add_prior(problem, opt, &trial, false);
      const double actual = cost - trial.cost;
      const double rho = pred > 0 ? actual / pred : -1;
      step_norm = std::sqrt(s.dg.squaredNorm() + s.dl.squaredNorm());
      if (std::isfinite(trial.cost) && actual > 0 && rho > 0) {
        accepted = true;
        const double rel = actual / std::max(cost, 1e-300);
        cost = trial.cost;
        lambda *= std::max(1.0 / 3.0, 1.0 - std::pow(2.0 * rho - 1.0, 3));
        nu = 2.0;
        ne = accumulate(problem, opt);
        if (opt.on_iteration)
          opt.on_iteration(it + 1, cost, std::sqrt(ne.ssr / std::max(1, ne.n_residuals / 2)),
                           lambda, step_norm);
        if (rel < opt.cost_tol) {
          sum.converged = true;
          sum.stop_reason = "cost_tol";
        }
      } else {
        problem.restore();
        lambda *= nu;
        nu *= 2;
        if (step_norm < opt.step_tol || lambda > 1e16) break;
      }
    }
    if (!accepted) {
      sum.converged = true;
      if (sum.stop_reason != "predicted_decrease") sum.stop_reason = "no_decrease";
      break;
    }
    if (sum.converged) {
      ++it;
      break;
    }
    if (step_norm < opt.step_tol) {
      ++it;
      sum.converged = true;
      sum.stop_reason = "step_tol";
      break;
    }
  }
  sum.iterations = it;
  sum.final_cost = cost;
  NormalEquations fin;
  NormalSink vs(problem, opt, &fin, false);
  problem.evaluate(false, vs);
  sum.rms_px = std::sqrt(vs.unweighted_ssr / std::max(1, fin.n_residuals / 2));
  return sum;
}

Covariance covariance(const BlockProblem& problem, const SolveOptions& opt) {
  Covariance c;
  const NormalEquations ne = accumulate(problem, opt);
  const int ng = problem.global_dim(), nl = problem.local_dim(), groups = problem.group_count();
  c.dof = ne.n_residuals - free_count(problem, opt);
  c.sigma2 = c.dof > 0 ? ne.ssr / c.dof : 0.0;
  Eigen::MatrixXd S = schur_complement(ne, opt);
  for (int i = 0; i < ng; ++i)
    if (is_fixed(opt.global_fixed, i)) S(i, i) = 1.0;
  Eigen::LDLT<Eigen::MatrixXd> ldlt(S);
  if (ldlt.info() != Eigen::Success || !(ldlt.vectorD().array() > 0).all()) return c;
  c.global = ldlt.solve(Eigen::MatrixXd::Identity(ng, ng));
  for (int i = 0; i < ng; ++i)
    if (is_fixed(opt.global_fixed, i)) {
      c.global.row(i).setZero();
      c.global.col(i).setZero();
    }
  if (nl > 0) {
    c.local.resize(groups);
    c.cross.resize(groups);
    for (int j = 0; j < groups; ++j) {
      Eigen::MatrixXd V, W;
      masked_local_block(ne, j, opt, &V, &W);
      for (int i = 0; i < ng; ++i)
        if (is_fixed(opt.global_fixed, i)) W.row(i).setZero();
      const Eigen::MatrixXd Vinv = V.ldlt().solve(Eigen::MatrixXd::Identity(nl, nl));
      c.cross[j] = -c.global * W * Vinv;                       // Cov(g, l_j)
      c.local[j] = Vinv - Vinv * W.transpose() * c.cross[j];  // Vinv + Vinv W^T Sg^-1 W Vinv
      for (int i = 0; i < nl; ++i)
        if (is_fixed(opt.local_fixed, i)) {
          c.local[j].row(i).setZero();
          c.local[j].col(i).setZero();
          c.cross[j].col(i).setZero();
        }
      c.local[j] *= c.sigma2;
      c.cross[j] *= c.sigma2;
    }
  }
  c.global *= c.sigma2;
  c.ok = c.global.allFinite();
  return c;
}

namespace {
struct Capture final : ResidualSink {
  Capture(int ng, int nl, int n) : ng(ng), nl(nl), r(2 * n, 0.0), G(2 * n * ng, 0.0), L(2 * n * nl, 0.0) {}
  void add(int point, int, const double* res, const double* Jg, const double* Jl) override {
    r[2 * point] = res[0];
    r[2 * point + 1] = res[1];
    if (Jg) std::copy(Jg, Jg + 2 * ng, G.begin() + 2 * point * ng);
    if (Jl && nl > 0) std::copy(Jl, Jl + 2 * nl, L.begin() + 2 * point * nl);
  }
  int ng, nl;
  std::vector<double> r, G, L;
};
}  // namespace

JacobianCheck check_jacobian(BlockProblem& p, double step, double floor) {
  const int ng = p.global_dim(), nl = p.local_dim(), n = p.point_count();
  const int groups = p.group_count();
  Capture ana(ng, nl, n);
  p.evaluate(true, ana);
  JacobianCheck out;
  std::vector<double> dg(ng, 0.0), dl(static_cast<std::size_t>(groups) * nl, 0.0);
  auto column = [&](bool local, int k) {
    Capture plus_c(ng, nl, n), minus_c(ng, nl, n);
    for (int sgn = -1; sgn <= 1; sgn += 2) {
      std::fill(dg.begin(), dg.end(), 0.0);
      std::fill(dl.begin(), dl.end(), 0.0);
      if (local)
        for (int j = 0; j < groups; ++j) dl[static_cast<std::size_t>(j) * nl + k] = sgn * step;
      else
        dg[k] = sgn * step;
      p.save();
      p.plus(dg.data(), dl.data());
      p.evaluate(false, sgn > 0 ? plus_c : minus_c);
      p.restore();
    }
    double diff = 0, scale = floor;
    for (int i = 0; i < 2 * n; ++i) {
      const double num = (plus_c.r[i] - minus_c.r[i]) / (2 * step);
      const double a = local ? ana.L[static_cast<std::size_t>(i) * nl + k]
                             : ana.G[static_cast<std::size_t>(i) * ng + k];
      diff = std::max(diff, std::fabs(num - a));
      scale = std::max(scale, std::fabs(a));
    }
    return diff / scale;
  };
  for (int k = 0; k < ng; ++k) out.global_rel_err.push_back(column(false, k));
  for (int k = 0; k < nl; ++k) out.local_rel_err.push_back(column(true, k));
  for (double e : out.global_rel_err) out.max_rel_err = std::max(out.max_rel_err, e);
  for (double e : out.local_rel_err) out.max_rel_err = std::max(out.max_rel_err, e);
  return out;
}

}  // namespace carm::fit::solve
