// Fitting a C-arm model to a dataset: the models M1, M2, M3 of the paper and the Dumay and
// per-view baselines (MODEL.md), with robust refinement, identifiability checks,
// uncertainty and the axis check (32)-(33). This header is the interface between the
// fitting engine (fitter/calib, fitter/solve) and its front ends (tools/carm_fit, bench).
#pragma once

#include "dataset/dataset.hpp"
#include "dataset/tolerances.hpp"
#include "model/model.hpp"

#include <array>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

namespace carm::fit {

struct FitOptions {
  // Empty: the most general model the data supports, and flex over it when cross-validation
  // says flex predicts held-out orientations better (flex_auto). Flex: M3 (M2 at one SID
  // without a plate series) with flex terms, or that base when no flex candidate beats it.
  std::optional<ModelKind> kind;
  bool flex_auto = true;          // with kind empty, try flex over M2 / M3
  std::optional<FlexBasisKind> flex_basis;  // empty: both bases compete in cross-validation
  int deg_u = -1, deg_v = -1;     // M2/M3 polynomial degrees; -1: chosen by cross-validation
  int max_degree = 4;             // cross-validation tries 0..max_degree
  int cv_folds = 7;               // folds of whole orientations
  double huber_px = 1.0;          // robust loss threshold, px (<= 0: plain least squares)
  double reject_sigmas = 5.0;     // reject points beyond this many robust sigmas
  int max_iterations = 100;
  std::uint32_t seed = 1;         // recorded in the output (fold assignment)
  // What counts as one SID, one angle, a usable view (dataset/tolerances.hpp); every stage,
  // the initialisation included, uses these.
  Tolerances tolerances;
  // Return a fit the quality gate refuses (residuals far above the per-view baseline or
  // the detection noise), and the physics checks' findings, as notes instead of throwing
  // QualityGateError / FitError (carm-fit --accept-poor-fit).
  bool accept_poor_fit = false;
  // Provenance the blob's META records (the fitter cannot compute it from the Dataset): the
  // SHA-256 of the input the dataset came from (all zero: unknown).
  std::array<std::uint8_t, 32> dataset_sha256{};
  // Threads for the baselines of calibrate(data, opt, kinds, out): >= 2 fits the Dumay
  // baseline beside the main fit. The figures do not depend on it.
  int jobs = 1;
  // Progress: a stage name and a fraction in [0, 1]; may be empty.
  std::function<void(const std::string& stage, double fraction)> progress;

  void validate() const;  // throws std::invalid_argument naming the bad option
};

struct IterationLog {
  std::string stage;  // e.g. "m1", "m2(2,3)"
  int iteration = 0;
  double cost = 0, rms_px = 0, lambda = 0, step_norm = 0;
};

struct ParamReport {
  std::string name;      // e.g. "r", "a.x", "E0.rx", "u0[3]"
  double value = 0, sigma = 0;  // sigma from the covariance with the n - p denominator
  bool held = false;     // held at `value` because the data cannot determine it
  std::string why;       // when held: the reason
};

struct ViewReport {
  int dataset_index = 0;
  double alpha_deg = 0, beta_deg = 0, sid_mm = 0;
  int n_points = 0, n_rejected = 0;
  double mean_px = 0, max_px = 0;
};

struct Rejection {
  int dataset_index = 0, point_id = 0;
  double residual_px = 0;
};

// (32)-(33), per view: the rotation angle and axis recovered from the view's own extrinsic.
struct AxisCheckRow {
  int dataset_index = 0;
  double alpha_deg = 0, beta_deg = 0;
  double alpha_angle_err_deg = 0, beta_angle_err_deg = 0;
  double alpha_axis_err_deg = -1, beta_axis_err_deg = -1;  // -1: angle 0, no axis
};

struct CvRow {
  int deg_u = 0, deg_v = 0;
  double heldout_mean_px = 0, heldout_rms_px = 0;
};

// One candidate of the flex cross-validation (MODEL.md "flex"): the rigid base model
// ("m2" / "m3") or a flex basis with the channels it corrects; error at the held-out
// orientations of its folds.
struct FlexCvRow {
  std::string candidate;  // e.g. "m3", "aspect+skew", "gravity order 1", "poly degree 2"
  int n_params = 0;       // free flex coefficients (0 for the base)
  double heldout_mean_px = 0, heldout_rms_px = 0;
  bool chosen = false;
};

// Projection uncertainty (1 sigma, px) at one orientation, from the parameter covariance.
struct UncertaintyRow {
  double alpha_deg = 0, beta_deg = 0, sid_mm = 0;
  bool inside_domain = true;
  double rms_px = 0, max_px = 0;  // over a lattice of points around the isocentre
};

struct FitResult {
  Model model;
  double rms_px = 0, mean_px = 0, max_px = 0;
  int n_points = 0, n_params = 0;
  std::vector<ViewReport> views;
  std::vector<IterationLog> log;
  std::vector<ParamReport> params;
  std::vector<Rejection> rejected;
  std::vector<AxisCheckRow> axis_check;
  std::vector<CvRow> cv;
  std::vector<FlexCvRow> flex_cv;  // flex models and the automatic choice: the candidates
  std::vector<UncertaintyRow> uncertainty;
  std::vector<std::string> notes;  // what was held, what was chosen and why
  double seconds = 0;
  // The quality gate (docs/model.md, "Quality gate"): the RMS of per-view cameras (own pose
  // and principal point, the model's f) over the same points, and the verdict.
  double per_view_rms_px = 0;
  bool gate_passed = true;  // false only when FitOptions::accept_poor_fit let it through
  std::string gate_reason;  // why the gate refused (empty when it passed)
};

struct FitError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// The fit ran but its residuals are far above what its own per-view cameras, or the
// detection noise, leave: the model is not what the data says (carm-fit exit 4). The
// message gives the figures and the likeliest causes in order.
struct QualityGateError : FitError {
  using FitError::FitError;
};

// Throws FitError with a reason a service engineer can act on, and QualityGateError when
// the fit fails the quality gate (unless opt.accept_poor_fit).
FitResult calibrate(const Dataset& data, const FitOptions& opt = {});

// A comparison fit beside the main one (carm-fit's report): Dumay or PerView with the
// figures calibrate() gives for that kind with accept_poor_fit, but started from the main
// fit's initialisation and M1 stage instead of redoing them, and the per-view baseline
// taken from the main fit's own per-view cameras when that fit is M1 (the same solves).
struct BaselineFit {
  ModelKind kind = ModelKind::Dumay;
  bool ran = false;
  std::string error;  // why it could not be fitted (when !ran)
  // When ran: the residual figures, rejections, n_params and the Model (what a report
  // compares); not the parameter table, axis check, uncertainty, per-view rms or gate. Its
  // seconds, log and notes cover the baseline's own stages.
  FitResult result;
};

// calibrate(), and the baselines `kinds` (Dumay, PerView) into *baselines in that order. A
// baseline that fails is reported in its entry, never thrown; the main fit throws as
// calibrate() does.
FitResult calibrate(const Dataset& data, const FitOptions& opt, const std::vector<ModelKind>& kinds,
                    std::vector<BaselineFit>* baselines);

// Quality-gate thresholds (docs/model.md, "Quality gate", with the measured margins).
constexpr double kGateExcessFloorPx = 3.0;   // excess rms never refused below this
constexpr double kGateExcessRatio = 4.0;     // excess rms refused above this x per-view rms
constexpr double kGateNoisePx = 3.0;         // per-view rms itself refused above this

}  // namespace carm::fit
