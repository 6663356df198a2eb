// A Levenberg-Marquardt engine for robust least squares whose parameters split into one
// global block and many small local blocks (one per group, e.g. per view), each residual
// touching the global block and the local block of its own group only. The normal
// equations are accumulated residual by residual (no dense Jacobian) and the local blocks
// are eliminated with a Schur complement, so one iteration costs O(m g^2 + n_groups g^2)
// for m residuals and g global parameters.
//
// The problem keeps its own state (rotations, unit vectors...) and applies tangent-space
// steps through plus(); the engine only sees tangent coordinates.
#pragma once

#include <Eigen/Core>

#include <functional>
#include <string>
#include <vector>

namespace carm::fit::solve {

// Receives one 2-vector residual (a pixel) of a problem evaluation.
class ResidualSink {
 public:
  virtual ~ResidualSink() = default;
  // point: index in [0, point_count) (for weights and rejection masks); group: the local
  // block the residual touches (ignored when local_dim is 0); r: residual, 2 values;
  // Jg: d r / d global tangent, 2 x global_dim row-major (nullptr on value-only passes);
  // Jl: d r / d local tangent, 2 x local_dim row-major (nullptr on value-only passes).
  virtual void add(int point, int group, const double* r, const double* Jg,
                   const double* Jl) = 0;
};

class BlockProblem {
 public:
  virtual ~BlockProblem() = default;
  virtual int global_dim() const = 0;  // tangent dimension of the global block
  virtual int group_count() const = 0;
  virtual int local_dim() const = 0;   // tangent dimension of each group's block (may be 0)
  virtual int point_count() const = 0;
  // Calls sink.add once per point at the current state. with_jacobian false: Jg = Jl = nullptr.
  // A point that cannot be evaluated (behind the source) is reported with a large residual.
  virtual void evaluate(bool with_jacobian, ResidualSink& sink) const = 0;
  // Moves the state by a tangent step: dg (global_dim), dl (group_count * local_dim).
  virtual void plus(const double* dg, const double* dl) = 0;
  // Global-only residuals that regularise the problem (a weak prior on terms the data may
  // barely see): not robustified, never rejected, not in the pixel rms, but in the cost, the
  // normal equations and the covariance. r gets prior_count() values, J prior_count() x
  // global_dim() row-major. None by default.
  virtual int prior_count() const { return 0; }
  virtual void prior(double* r, double* J) const {
    (void)r;
    (void)J;
  }
  virtual void save() = 0;     // remember the current state
  virtual void restore() = 0;  // go back to the last saved state
};

struct SolveOptions {
  int max_iterations = 100;
  double huber_px = 1.0;  // Huber threshold on the point's residual norm; <= 0: plain LS
  double cost_tol = 1e-10;  // stop when the (predicted) relative cost decrease is below this
  double step_tol = 1e-12;  // stop when the scaled step is below this
  double initial_lambda = 1e-4;
  std::vector<bool> global_fixed;  // per global tangent index; empty: all free
  std::vector<bool> local_fixed;   // per local tangent index (same in every group)
  std::vector<bool> active;        // per point; empty: all active (rejected points off)
  // Called after each iteration: iteration, cost, rms px, lambda, step norm.
  std::function<void(int, double, double, double, double)> on_iteration;
};

// The normal equations J^T W J, J^T W r of the robust problem at one state, in blocks.
struct NormalEquations {
  Eigen::MatrixXd U;               // global x global
  Eigen::VectorXd gg;              // global gradient
  std::vector<Eigen::MatrixXd> W;  // per group: global x local
  std::vector<Eigen::MatrixXd> V;  // per group: local x local
  std::vector<Eigen::VectorXd> gl; // per group: local gradient
  double cost = 0;                 // sum of the robust loss (0.5 r^2 inside the threshold)
  double ssr = 0;                  // sum of w |r|^2 over active points
  int n_residuals = 0;             // active residual scalars (2 per point)
};

struct SolveSummary {
  int iterations = 0;
  double initial_cost = 0, final_cost = 0;
  double rms_px = 0;  // sqrt(ssr / active points) over the active points, unweighted
  bool converged = false;
  std::string stop_reason;
};

// Accumulates the normal equations at the current state (with the options' weights).
NormalEquations accumulate(const BlockProblem& problem, const SolveOptions& opt);

// Schur complement S = U - sum W V^-1 W^T of the free parameters (fixed rows/cols zero).
Eigen::MatrixXd schur_complement(const NormalEquations& ne, const SolveOptions& opt);

SolveSummary solve(BlockProblem& problem, const SolveOptions& opt);

// Covariance of the tangent parameters from (J^T W J)^-1 * ssr / (n - p), at the current
// state. Fixed parameters get zero rows/columns.
struct Covariance {
  Eigen::MatrixXd global;                 // global x global
  std::vector<Eigen::MatrixXd> local;     // per group: local x local
  std::vector<Eigen::MatrixXd> cross;     // per group: global x local
  double sigma2 = 0;                      // ssr / (n - p)
  int dof = 0;                            // n - p
  bool ok = false;                        // false when the global block is singular
};
Covariance covariance(const BlockProblem& problem, const SolveOptions& opt);

// Central finite differences of a problem's residuals against its analytic Jacobian, at
// the current state (the state is restored). Per tangent column: the largest absolute
// difference over all residuals divided by max(largest |analytic| entry of the column,
// `floor`). Local columns are perturbed in every group at once (a residual sees one group).
struct JacobianCheck {
  std::vector<double> global_rel_err;  // per global tangent index
  std::vector<double> local_rel_err;   // per local tangent index
  double max_rel_err = 0;
};
JacobianCheck check_jacobian(BlockProblem& problem, double step = 1e-6, double floor = 1e-9);

}  // namespace carm::fit::solve
