// The pieces of calibrate(): building the problem from a dataset, the robust staged solve
// with rejection, the identifiability check, cross-validation of the u0/v0 degrees, the
// per-view fits, the axis check, the covariance and the projection uncertainty.
// Internal to fitter/calib, exposed for the tests and the solver benchmark.
#pragma once

#include "calib/calibrate.hpp"
#include "calib/chain_problem.hpp"
#include "init/initialize.hpp"
#include "solve/block_lm.hpp"
#include "util/decimals.hpp"  // decimals(): the numbers of notes and reasons

#include <chrono>
#include <string>
#include <vector>

namespace carm::fit {

// The polynomial normalisation of a set of views: centre and half-range of the angles
// (half-range 30 deg when an angle never changes, so the basis stays finite).
AnglePoly poly_frame(const std::vector<ViewKey>& views, int degree);

// A ChainData over dataset views (indices into data.views); points with unknown ids are
// skipped. The basis uses the polynomial frame `frame` (its degree ignored) at degrees du, dv.
ChainData build_chain_data(const Dataset& data, const std::vector<int>& view_indices,
                           const AnglePoly& frame, int deg_u, int deg_v);

// The motion views at `sid` (within tol.same_sid_mm; any SID when any_sid) with
// tol.min_points_per_view or more points of known id that are not degenerate
// (init/input_checks.hpp): the views a model can use.
std::vector<int> usable_motion_views(const Dataset& d, double sid, bool any_sid,
                                     const Tolerances& tol);

// The SIDs of the dataset views `views`, grouped tol.same_sid_mm apart (the first view of a
// group stands for it), with their view counts.
std::vector<std::pair<double, int>> sid_groups(const Dataset& d, const std::vector<int>& views,
                                               const Tolerances& tol);

// Fold of each of n views for k-fold cross-validation over whole orientations: a seeded
// shuffle, then round robin (folds = min(folds, n)).
std::vector<int> orientation_folds(int n_views, int folds, std::uint32_t seed);

// The views `keep` (indices into d.views) of a ChainData with their points, and the
// matching entries of a per-point mask. max_points_per_view > 0: only that many of each
// view's points where the mask is set, evenly spread over the view's list.
ChainData chain_subset(const ChainData& d, const std::vector<int>& keep,
                       const std::vector<bool>& mask, std::vector<bool>* mask_out,
                       int max_points_per_view = 0);

// Per-point residuals (2 each) of a problem at its current state; inactive points too.
std::vector<Eigen::Vector2d> residuals(const solve::BlockProblem& p);

// A parameter the data cannot determine, found from the column-scaled normal matrix.
struct HeldParam {
  int index = 0;  // global tangent index
  std::string name, why;
};

// Relative eigenvalue below which a direction of the column-scaled (unit-diagonal) normal
// matrix counts as undetermined. Rounding in the accumulated normal matrix sits near
// 1e-13 relative for ~1e5 residuals; genuinely weak but determined directions of the
// designs we meet are above 1e-8. 1e-10 sits between, and a direction this weak would
// amplify pixel noise by >= 1e5 in that parameter combination anyway.
constexpr double kIdentifiabilityThreshold = 1e-10;

// Finds undetermined directions among the free global parameters (mask `fixed`) and
// chooses parameters to hold, in the order of preference r, Eac, a, p, delta, k, polynomial
// terms, others; appends them to `held` and sets them in `fixed`. `design` explains the
// reason in words (e.g. "beta never changes"). Returns the smallest relative eigenvalue
// of the free block after holding.
// threshold: the relative eigenvalue below which a direction counts as undetermined;
// flex_first: hold flex terms (translations first, highest order first) before any other.
double hold_undetermined(const ChainProblem& p, const solve::SolveOptions& so,
                         std::vector<bool>* fixed, std::vector<HeldParam>* held,
                         const std::string& design,
                         double threshold = kIdentifiabilityThreshold, bool flex_first = false);

// A baseline calibrate() was asked for, and why its own kind is refused (empty: not).
struct BaselineRequest {
  ModelKind kind;
  std::string refused;
};

class FitContext {
 public:
  FitContext(const Dataset& data, const FitOptions& opt) : data_(data), opt_(opt) {}
  void note(const std::string& s) { notes_.push_back(s); }
  // When run() finished the main fit's report (before the baselines it waits for).
  std::chrono::steady_clock::time_point main_done() const { return main_done_; }
  // kind: M1, M2, M3, Dumay or PerView; try_flex (M2 / M3 only): flex terms over it when
  // cross-validation prefers them (the result's model kind is then Flex).
  // baselines: fitted from this run's initialisation and M1 stage into *baselines_out
  // (fit_baselines.cpp).
  FitResult run(ModelKind kind, double sid_main, bool try_flex = false,
                const std::vector<BaselineRequest>& baselines = {},
                std::vector<BaselineFit>* baselines_out = nullptr);

 private:
  struct Fit {
    ChainData data;
    ChainConfig cfg;
    ChainState state;
    std::vector<bool> active;
    std::vector<bool> fixed;  // global mask (held + chosen fixed)
    std::vector<HeldParam> held;
    solve::SolveSummary summary;
  };

  // One camera per view and each point's inlier flag (per_view_fits).
  struct PerViewSet {
    std::vector<PerViewCamera> cams;
    std::vector<bool> active;
  };

  // Staged robust solve: `stages` are lists of blocks to hold in each stage (the last
  // stage frees everything not held); Huber, then rejection rounds.
  void robust_fit(Fit* fit, const std::vector<std::vector<std::string>>& stages,
                  const std::vector<std::string>& always_fixed, const std::string& name,
                  bool check_identifiability);
  void hold_r_if_not_estimated(const InitResult& init, Fit* fit);
  void check_other_sids(const InitResult& init, double sid_main);
  // Refuses (QualityGateError) a fit far above its per-view baseline or the noise.
  void quality_gate(ModelKind kind, FitResult* res);
  solve::SolveOptions solve_options(const Fit& fit) const;
  std::string design_words(const ChainData& d) const;
  void cross_validate(const Fit& m1, int* du, int* dv, std::vector<double>* cu,
                      std::vector<double>* cv, const AnglePoly& frame);
  // One camera per view (own pose and principal point, the model's f); `active` gets each
  // point's inlier flag from its view's own robust fit.
  std::vector<PerViewCamera> per_view_fits(const Fit& base, std::vector<bool>* active);
  // The report and the Model of a fitted chain (fit_finish.hpp has the jobs it calls).
  // known: the per-view cameras of this same fit, already computed (not solved again).
  // The per-view cameras it used go to *used when not null. figures_only (a baseline): the
  // residual figures, rejections, n_params and the Model only; no per-view cameras unless
  // they are the model, no covariance, parameter table, axis check, uncertainty or gate.
  void finish(const Fit& fit, ModelKind kind, double sid_main, FitResult* res,
              const PerViewSet* known = nullptr, PerViewSet* used = nullptr,
              bool figures_only = false);
  // The Dumay model (the ideal chain, MODEL.md) started from the M1 fit over `views`.
  Fit dumay_from_m1(const Fit& m1, const std::vector<int>& views, const AnglePoly& frame1);
  // fit_baselines.cpp. One baseline from the M1 fit, on a context of its own (options of
  // calibrate() for that kind with accept_poor_fit); m1_cams: the per-view cameras of m1
  // when the main fit computed them. Catches what the fit throws into the entry.
  BaselineFit baseline(const BaselineRequest& req, const Fit& m1, const std::vector<int>& views,
                       const AnglePoly& frame1, double sid_main, const PerViewSet* m1_cams) const;
  void recheck_identifiability(ModelKind kind, Fit* fit, ChainProblem* prob);
  void refuse_implausible(ModelKind kind, const FitResult& res) const;
  // flex_fit.cpp. The base fit (M2 or M3) with flex terms; the basis, its order and the
  // channels chosen by cross-validation over whole orientations against the base itself.
  // Returns false (and leaves *out alone) when no flex candidate beats the base there.
  bool fit_flex(const Fit& base, const std::string& base_name, Fit* out);
  // Mean / rms point error at the held-out views of each fold, refitting on the others
  // from `start` with its mask (no rejection, no new holds).
  void fold_errors(const Fit& start, const std::vector<int>& fold, double* mean, double* rms);

  const Dataset& data_;
  const FitOptions& opt_;
  std::vector<std::string> notes_;
  std::vector<IterationLog> log_;
  std::vector<CvRow> cv_rows_;
  std::vector<FlexCvRow> flex_cv_rows_;
  std::string stage_;
  std::chrono::steady_clock::time_point main_done_{};
  bool quiet_ = false;  // per-view fits, cross-validation folds: no iteration log
  // Sets quiet_ for a scope; restores it also when the work throws.
  class QuietScope {
   public:
    explicit QuietScope(bool& flag) : flag_(flag), was_(flag) { flag_ = true; }
    ~QuietScope() { flag_ = was_; }
    QuietScope(const QuietScope&) = delete;
    QuietScope& operator=(const QuietScope&) = delete;

   private:
    bool& flag_;
    bool was_;
  };
};

}  // namespace carm::fit
