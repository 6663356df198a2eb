// The solver choice, measured: the same M1 problem (the simulator's default C-arm on the
// paper grid, 56 views x ~650 points, 0.1 px noise), the same start (initialize()), plain
// least squares, solved by
//   1. fitter/solve's block LM (normal equations per residual, Schur on the 2x2 blocks),
//   2. Eigen's unsupported LevenbergMarquardt (MINPACK lmder: dense QR of the m x p J),
//   3. OpenCV's cv::LMSolver (dense J, normal equations J^T J by cv::mulTransposed).
// The dense solvers see the parameters as one tangent vector x around the start
// (state = start [+] x) and get the analytic Jacobian of the tangent at the current state,
// which equals d r / d x up to O(|x_rot|) for the rotation and axis blocks (|x_rot| ~ 1e-3).
// Usage: bench_solver [--seeds N] [--iteration]   (N > 0 also runs the automatic init on N
// random C-arms; --iteration: the block LM and its iteration's parts only, e.g. under
// valgrind --tool=callgrind for instruction counts that do not depend on the machine's load)
#include "calib/calibrate.hpp"
#include "calib/chain_problem.hpp"
#include "calib/fit_tools.hpp"
#include "init/initialize.hpp"
#include "sim/sim.hpp"
#include "solve/block_lm.hpp"
#include "truth/truth.hpp"

#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <unsupported/Eigen/NonLinearOptimization>

#include <algorithm>
#include <chrono>
#include <ctime>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <vector>

using namespace carm::fit;

namespace {

double now() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

struct Dense final : solve::ResidualSink {
  Dense(int ng, int nl, int n, bool jac) : ng(ng), nl(nl), r(2 * n), J(jac ? 2 * n : 0, ng + 0) {}
  int ng, nl;
  Eigen::VectorXd r;
  Eigen::MatrixXd J;  // filled by the caller's layout: global, then 2 per group
  std::vector<int> group;
  void add(int point, int g, const double* res, const double* Jg, const double* Jl) override {
    r(2 * point) = res[0];
    r(2 * point + 1) = res[1];
    if (J.rows() == 0 || !Jg) return;
    for (int k = 0; k < 2; ++k) {
      for (int c = 0; c < ng; ++c) J(2 * point + k, c) = Jg[k * ng + c];
      for (int c = 0; c < nl; ++c) J(2 * point + k, ng + 2 * g + c) = Jl[k * nl + c];
    }
  }
};

// r(x) and J(x) of the problem at start [+] x.
struct Tangent {
  const ChainData* data;
  ChainConfig cfg;
  ChainState start;
  int ng = 0, np = 0, m = 0;
  mutable int n_eval = 0, n_jac = 0;
  Tangent(const ChainData* d, const ChainConfig& c, const ChainState& s) : data(d), cfg(c), start(s) {
    ChainProblem p(d, c, s);
    ng = p.global_dim();
    np = ng + 2 * p.group_count();
    m = 2 * p.point_count();
  }
  ChainProblem at(const double* x) const {
    ChainProblem p(data, cfg, start);
    p.plus(x, x + ng);
    return p;
  }
  void eval(const double* x, Eigen::VectorXd* r, Eigen::MatrixXd* J) const {
    ChainProblem p = at(x);
    Dense d(ng, 2, m / 2, J != nullptr);
    if (J) d.J.setZero(m, np);
    p.evaluate(J != nullptr, d);
    *r = d.r;
    if (J) *J = d.J;
    ++(J ? n_jac : n_eval);
  }
};

struct EigenFunctor {
  typedef double Scalar;
  enum { InputsAtCompileTime = Eigen::Dynamic, ValuesAtCompileTime = Eigen::Dynamic };
  typedef Eigen::VectorXd InputType;
  typedef Eigen::VectorXd ValueType;
  typedef Eigen::MatrixXd JacobianType;
  const Tangent* t;
  int inputs() const { return t->np; }
  int values() const { return t->m; }
  int operator()(const Eigen::VectorXd& x, Eigen::VectorXd& f) const {
    t->eval(x.data(), &f, nullptr);
    return 0;
  }
  int df(const Eigen::VectorXd& x, Eigen::MatrixXd& J) const {
    Eigen::VectorXd r;
    t->eval(x.data(), &r, &J);
    return 0;
  }
};

class CvCallback final : public cv::LMSolver::Callback {
 public:
  explicit CvCallback(const Tangent* t) : t_(t) {}
  bool compute(cv::InputArray param, cv::OutputArray err, cv::OutputArray J) const override {
    cv::Mat x = param.getMat();
    Eigen::VectorXd r;
    Eigen::MatrixXd Je;
    const bool need_j = J.needed();
    t_->eval(x.ptr<double>(), &r, need_j ? &Je : nullptr);
    err.create(t_->m, 1, CV_64F);
    cv::Mat e = err.getMat();
    std::memcpy(e.ptr<double>(), r.data(), sizeof(double) * t_->m);
    if (need_j) {
      J.create(t_->m, t_->np, CV_64F);
      cv::Mat j = J.getMat();
      for (int i = 0; i < t_->m; ++i)
        for (int c = 0; c < t_->np; ++c) j.at<double>(i, c) = Je(i, c);
    }
    return true;
  }

 private:
  const Tangent* t_;
};

double cost_at(const Tangent& t, const Eigen::VectorXd& x) {
  Eigen::VectorXd r;
  t.eval(x.data(), &r, nullptr);
  return 0.5 * r.squaredNorm();
}

}  // namespace

int main(int argc, char** argv) {
  int seeds = 0;
  bool iteration_only = false;
  for (int i = 1; i < argc; ++i)
    if (!std::strcmp(argv[i], "--seeds") && i + 1 < argc) seeds = std::atoi(argv[++i]);
    else if (!std::strcmp(argv[i], "--iteration")) iteration_only = true;

  const SimCarm carm = default_carm();
  SimOptions so;
  so.noise_px = 0.1;
  const Dataset data = simulate(carm, so);
  double t0 = now();
  const InitResult init = initialize(data, 1000.0);
  const double t_init = now() - t0;

  const AnglePoly frame = poly_frame({}, 0);
  const ChainData cd = build_chain_data(data, init.views, frame, 0, 0);
  ChainConfig cfg;
  ChainState start;
  start.kin = init.kin;
  start.f = init.f_px;
  start.pp = init.pp;
  const Tangent tan(&cd, cfg, start);
  std::printf("problem: %zu views, %d residual scalars, %d parameters (init %.3f s)\n",
              cd.views.size(), tan.m, tan.np, t_init);
  const double c0 = cost_at(tan, Eigen::VectorXd::Zero(tan.np));

  // 1. Block LM.
  ChainProblem bp(&cd, cfg, start);
  solve::SolveOptions o;
  o.huber_px = 0;
  t0 = now();
  const solve::SolveSummary s = solve::solve(bp, o);
  const double t_block = now() - t0;
  std::printf("%-28s %9s %6s %14s\n", "solver", "time s", "iter", "final cost");
  std::printf("%-28s %9.4f %6d %14.6f   (start cost %.3f)\n", "block LM (fitter/solve)", t_block,
              s.iterations, s.final_cost, c0);

  // One iteration's parts at the solution, median of 15 runs each, against what the sparsity
  // allows: the same normal equations accumulated from a Jacobian already stored (the
  // products J^T J of its non-zeros and nothing else), measured in this run.
  {
    auto median_of = [](auto&& work) {
      std::vector<double> t;
      for (int k = 0; k < 15; ++k) {
        const double a = now();
        work();
        t.push_back(now() - a);
      }
      std::sort(t.begin(), t.end());
      return t[t.size() / 2];
    };
    struct Stored final : solve::ResidualSink {
      std::vector<double> r, g, l;
      std::vector<int> group;
      int ng = 0, nl = 0;
      void add(int, int grp, const double* res, const double* Jg, const double* Jl) override {
        r.insert(r.end(), res, res + 2);
        g.insert(g.end(), Jg, Jg + 2 * ng);
        l.insert(l.end(), Jl, Jl + 2 * nl);
        group.push_back(grp);
      }
    } st;
    st.ng = bp.global_dim();
    st.nl = bp.local_dim();
    bp.evaluate(true, st);
    struct Discard final : solve::ResidualSink {
      double sum = 0;
      void add(int, int, const double* res, const double*, const double*) override { sum += res[0]; }
    } discard;
    const int ng = st.ng, nl = st.nl, n = static_cast<int>(st.group.size());
    std::vector<double> U(ng * ng), W(static_cast<std::size_t>(bp.group_count()) * ng * nl),
        V(static_cast<std::size_t>(bp.group_count()) * nl * nl), gg(ng), gl(bp.group_count() * nl);
    const double t_ref = median_of([&] {
      std::fill(U.begin(), U.end(), 0.0);
      std::fill(W.begin(), W.end(), 0.0);
      std::fill(V.begin(), V.end(), 0.0);
      std::fill(gg.begin(), gg.end(), 0.0);
      std::fill(gl.begin(), gl.end(), 0.0);
      for (int i = 0; i < n; ++i) {
        const double* g0 = &st.g[static_cast<std::size_t>(i) * 2 * ng];
        const double* g1 = g0 + ng;
        const double* l0 = &st.l[static_cast<std::size_t>(i) * 2 * nl];
        const double* l1 = l0 + nl;
        const double r0 = st.r[2 * i], r1 = st.r[2 * i + 1];
        for (int c = 0; c < ng; ++c) {
          for (int k = 0; k <= c; ++k) U[c * ng + k] += g0[c] * g0[k] + g1[c] * g1[k];
          gg[c] += g0[c] * r0 + g1[c] * r1;
        }
        double* w = &W[static_cast<std::size_t>(st.group[i]) * ng * nl];
        double* v = &V[static_cast<std::size_t>(st.group[i]) * nl * nl];
        for (int k = 0; k < nl; ++k) {
          for (int c = 0; c < ng; ++c) w[k * ng + c] += l0[k] * g0[c] + l1[k] * g1[c];
          for (int k2 = 0; k2 < nl; ++k2) v[k * nl + k2] += l0[k] * l0[k2] + l1[k] * l1[k2];
          gl[st.group[i] * nl + k] += l0[k] * r0 + l1[k] * r1;
        }
      }
    });
    solve::NormalEquations ne;
    const double t_acc = median_of([&] { ne = solve::accumulate(bp, o); });
    const double t_jac = median_of([&] { bp.evaluate(true, discard); });
    const double t_val = median_of([&] { bp.evaluate(false, discard); });
    const double t_schur = median_of([&] { solve::schur_complement(ne, o); });
    std::printf("one iteration of the block LM at the solution (median of 15; %d points, %d + %d x %d "
                "parameters):\n", n, ng, bp.group_count(), nl);
    std::printf("  accumulate (r, J, normal equations) %8.3f ms  = %.2fx the stored-J reference\n",
                1e3 * t_acc, t_acc / t_ref);
    std::printf("    of which evaluate with J         %8.3f ms\n", 1e3 * t_jac);
    std::printf("  evaluate, values only (the trial)  %8.3f ms\n", 1e3 * t_val);
    std::printf("  Schur complement (reduced system)  %8.3f ms\n", 1e3 * t_schur);
    std::printf("  reference: J^T J from a stored J   %8.3f ms (%.1f ns per point; U(0,0) %.6g)\n",
                1e3 * t_ref, 1e9 * t_ref / n, U[0]);
  }

  if (iteration_only) return 0;

  // 2. Eigen dense LM (MINPACK).
  {
    EigenFunctor f{&tan};
    Eigen::LevenbergMarquardt<EigenFunctor> lm(f);
    lm.parameters.maxfev = 400;
    lm.parameters.xtol = 1e-10;
    lm.parameters.ftol = 1e-12;
    Eigen::VectorXd x = Eigen::VectorXd::Zero(tan.np);
    tan.n_eval = tan.n_jac = 0;
    t0 = now();
    lm.minimize(x);
    const double t = now() - t0;
    std::printf("%-28s %9.4f %6d %14.6f   (%d r evals, %d J evals; ratio to block %.1fx)\n",
                "Eigen LevenbergMarquardt", t, static_cast<int>(lm.iter), cost_at(tan, x),
                tan.n_eval, tan.n_jac, t / t_block);
  }
  // 3. OpenCV LMSolver.
  {
    cv::Ptr<CvCallback> cb = cv::makePtr<CvCallback>(&tan);
    cv::Ptr<cv::LMSolver> lm = cv::LMSolver::create(cb, 100, 1e-12);
    cv::Mat x = cv::Mat::zeros(tan.np, 1, CV_64F);
    tan.n_eval = tan.n_jac = 0;
    t0 = now();
    const int it = lm->run(x);
    const double t = now() - t0;
    Eigen::VectorXd xe(tan.np);
    for (int i = 0; i < tan.np; ++i) xe(i) = x.at<double>(i);
    std::printf("%-28s %9.4f %6d %14.6f   (%d r evals, %d J evals; ratio to block %.1fx)\n",
                "OpenCV cv::LMSolver", t, it, cost_at(tan, xe), tan.n_eval, tan.n_jac,
                t / t_block);
  }

  // The whole M1 calibrate() (init included) for the performance target.
  {
    FitOptions fo;
    fo.kind = ModelKind::M1;
    t0 = now();
    const std::clock_t c_start = std::clock();
    const FitResult r = calibrate(data, fo);
    const double cpu = double(std::clock() - c_start) / CLOCKS_PER_SEC;
    std::printf("calibrate(M1) from the dataset to the report: %.3f s wall, %.3f s CPU "
                "(init %.3f s wall of it; the CPU figure is the one that does not depend on "
                "the machine's load)\n", now() - t0, cpu, t_init);
    std::string last;
    int n = 0;
    for (const IterationLog& l : r.log) {
      if (l.stage != last && !last.empty()) {
        std::printf("  stage %-16s %3d iterations\n", last.c_str(), n);
        n = 0;
      }
      last = l.stage;
      ++n;
    }
    if (!last.empty()) std::printf("  stage %-16s %3d iterations\n", last.c_str(), n);
  }

  // Automatic init on random C-arms (half of them with the 90-degree roll).
  int ok = 0;
  for (int seed = 1; seed <= seeds; ++seed) {
    RandomCarmOptions ro;
    ro.roll90 = seed % 2 == 0;
    ro.flip_alpha_sense = seed % 5 == 0;
    const SimCarm c = random_carm(seed, ro);
    SimOptions s2;
    s2.noise_px = 0.1;
    s2.seed = 1000 + seed;
    const Dataset d = simulate(c, s2);
    FitOptions fo;
    fo.kind = ModelKind::M1;
    try {
      const FitResult r = calibrate(d, fo);
      std::vector<Ray> rays;
      for (const auto& o2 : s2.orientations) rays.push_back(central_ray(c.P(o2.alpha_deg, o2.beta_deg, 1000)));
      const auto lat = lattice_around(rays_centre(rays), 100.0, 5);
      const TruthSummary e = model_truth_error(
          r.model, r.model.domain.views, [&](double a, double b, double sd) { return c.P(a, b, sd); }, lat);
      const bool good = e.mean_px <= 0.02;
      ok += good;
      std::printf("seed %2d roll90 %d flip %d: rms %.4f px, truth mean %.4f px, %.3f s %s\n", seed,
                  ro.roll90, ro.flip_alpha_sense, r.rms_px, e.mean_px, r.seconds, good ? "" : "FAIL");
    } catch (const std::exception& e) {
      std::printf("seed %2d: FAILED: %s\n", seed, e.what());
    }
  }
  if (seeds > 0) std::printf("%d / %d random C-arms within 0.02 px of truth\n", ok, seeds);
  return 0;
}
