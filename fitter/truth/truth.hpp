// Error of a fitted model against known truth (a simulated C-arm): the pixel distance
// between the true and the fitted projections of a lattice of points around the
// isocentre, as the acceptance figures define it.
//
// The lattice (docs/usage.md, "Error against truth"): 5 x 5 x 5 points at 50 mm pitch,
// spanning +-100 mm along the world (phantom) axes, centred at the point nearest, in the
// least-squares sense, to the TRUE central rays of the motion views. Centring on the rays
// rather than on the board keeps the lattice where the C-arm actually images, wherever the
// board was put. The centre is computed once per C-arm and used for every view.
#pragma once

#include "model/model.hpp"

#include <functional>
#include <stdexcept>
#include <string>
#include <vector>

namespace carm::fit {

// The lattice itself and the rays are geometry/geometry.hpp's (lattice_around,
// central_ray, rays_centre).

struct TruthError {
  double mean_px = 0, max_px = 0;
};

// Pixel distance between the projections of each lattice point under P_true and P_fit.
// A point in front of the true camera but behind the fitted one counts as an infinite
// error (the fit is then unusable); points behind the true camera are skipped.
TruthError truth_error_px(const Mat34& P_true, const Mat34& P_fit,
                          const std::vector<Vec3>& lattice);
double mean_truth_error_px(const Mat34& P_true, const Mat34& P_fit,
                           const std::vector<Vec3>& lattice);

// The simulator's truth file (tools/sim, written by carm-sim beside dataset.json): the
// true camera matrix of every view, keyed by the console read-outs of the dataset.
struct TruthView {
  double alpha_deg = 0, beta_deg = 0, sid_mm = 0;
  bool plate_on_detector = false;  // plate views live in the plate's frame, not the world's
  Mat34 P = Mat34::Zero();
  double f_px = 0, u0_px = 0, v0_px = 0;
};

struct Truth {
  std::string path;
  std::vector<TruthView> views;    // parallel to the dataset's views
  std::vector<TruthView> holdout;  // views not in the dataset (carm-sim --holdout)
  long long seed = -1;             // the C-arm's seed; -1 when the file does not say
};

struct TruthFileError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

Truth read_truth_json(const std::string& path);  // throws TruthFileError naming the field

// The lattice of the header comment for this C-arm: centred on its motion views' central
// rays. Throws TruthFileError when the truth has no motion view.
std::vector<Vec3> truth_lattice(const Truth& truth);

// The truth view of a console read-out (motion views only), or nullptr.
const TruthView* find_truth_view(const Truth& truth, double alpha_deg, double beta_deg,
                                 double sid_mm, double tol = 1e-6);

struct ViewTruthError {
  double alpha_deg = 0, beta_deg = 0, sid_mm = 0;
  double mean_px = 0, max_px = 0;
};

struct TruthSummary {
  std::vector<ViewTruthError> views;
  double mean_px = 0;  // mean over the views of each view's mean
  double max_px = 0;   // largest lattice-point error over all views
  double worst_view_mean_px = 0;
};

// The fitted model's error at each (alpha, beta, sid) through reference_eval, against
// P_true(alpha, beta, sid). Throws std::runtime_error when the model cannot answer a query
// (e.g. an M1/M2 model asked at another SID).
using TrueCamera = std::function<Mat34(double alpha_deg, double beta_deg, double sid_mm)>;
TruthSummary model_truth_error(const Model& fit, const std::vector<ViewKey>& at,
                               const TrueCamera& P_true, const std::vector<Vec3>& lattice);

// The same at every calibrated view of the model (its domain's view list), against the
// truth file. Throws std::runtime_error naming a calibrated view the truth file lacks.
TruthSummary model_truth_error(const Model& fit, const Truth& truth);

// The same at the truth file's held-out motion views that the model can answer (a
// fixed-focal model answers only at its SID; M1 and per-view models, whose answers away
// from a calibrated view borrow its principal point, are not judged there); empty when none.
TruthSummary model_holdout_error(const Model& fit, const Truth& truth);

}  // namespace carm::fit
