#include "calib/calibrate.hpp"

#include "calib/chain_problem.hpp"
#include "blob/blob.hpp"
#include "calib/fit_tools.hpp"
#include "init/initialize.hpp"
#include "init/input_checks.hpp"

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <map>
#include <numeric>
#include <random>
#include <set>
#include <sstream>
#include <stdexcept>

namespace carm::fit {

namespace {

// The SIDs of the motion views, grouped tol.same_sid_mm apart, with their view counts.
std::vector<std::pair<double, int>> motion_sids(const Dataset& d, const Tolerances& tol) {
  std::vector<int> motion;
  for (std::size_t i = 0; i < d.views.size(); ++i)
    if (d.views[i].setup == Setup::Motion) motion.push_back(static_cast<int>(i));
  return sid_groups(d, motion, tol);
}

// Three or more distinct SIDs (tol.same_sid_mm apart) of plate views: (31) has 3 unknowns.
bool has_plate_series(const Dataset& d, const Tolerances& tol) {
  std::vector<double> sids;
  for (const DatasetView& v : d.views)
    if (v.setup == Setup::PlateOnDetector) sids.push_back(v.sid_mm);
  std::sort(sids.begin(), sids.end());
  int distinct = 0;
  for (std::size_t i = 0; i < sids.size(); ++i)
    distinct += i == 0 || sids[i] - sids[i - 1] > tol.same_sid_mm;
  return distinct >= 3;
}

// What the default runtime can load (fitter/blob/blob.hpp), checked before the fit rather
// than by the blob writer after it.
void check_blob_limits(const Dataset& d, ModelKind kind, double sid_main, const Tolerances& tol) {
  const std::size_t n_main = usable_motion_views(d, sid_main, false, tol).size();
  // M3 covers every SID; the other models the views at sid_main.
  const std::size_t n_domain =
      kind == ModelKind::M3 ? usable_motion_views(d, 0, true, tol).size() : n_main;
  if (n_domain > kBlobMaxViews)
    throw FitError("the model would list " + std::to_string(n_domain) +
                   " calibrated views; the blob format holds at most " +
                   std::to_string(kBlobMaxViews) + " (CARM_MAX_VIEWS): calibrate from fewer views");
  auto refuse = [&](const char* name, std::size_t limit, const char* macro) {
    throw FitError("model " + std::string(name) + " stores every calibrated view and the default "
                   "runtime loads at most " + std::to_string(limit) + " (" + macro + "); this "
                   "dataset has " + std::to_string(n_main) + " views at SID " + decimals(sid_main, 1) +
                   " mm: choose --model m2 (one polynomial for any number of views), calibrate "
                   "from fewer views, or build the runtime with -D" + macro + "=" +
                   std::to_string(n_main) + " and use that build everywhere the blob is read");
  };
  if (kind == ModelKind::M1 && n_main > kBlobMaxM1Views)
    refuse("m1", kBlobMaxM1Views, "CARM_MAX_M1_VIEWS");
  if (kind == ModelKind::PerView && n_main > kBlobMaxPerViewViews)
    refuse("per-view", kBlobMaxPerViewViews, "CARM_MAX_PER_VIEW_VIEWS");
}

}  // namespace

void FitOptions::validate() const {
  auto bad = [](const std::string& m) { throw std::invalid_argument(m); };
  // The blob stores polynomials up to degree kBlobMaxPolyDegree (CARM_MAX_POLY_DEGREE).
  const std::string dmax = std::to_string(kBlobMaxPolyDegree);
  if (deg_u < -1 || deg_u > kBlobMaxPolyDegree)
    bad("FitOptions::deg_u must be -1 (cross-validate) or 0.." + dmax + " (the blob's limit)");
  if (deg_v < -1 || deg_v > kBlobMaxPolyDegree)
    bad("FitOptions::deg_v must be -1 (cross-validate) or 0.." + dmax + " (the blob's limit)");
  if (max_degree < 0 || max_degree > kBlobMaxPolyDegree)
    bad("FitOptions::max_degree must be in 0.." + dmax + " (the blob's limit)");
  if (cv_folds < 2) bad("FitOptions::cv_folds must be >= 2");
  if (!std::isfinite(huber_px)) bad("FitOptions::huber_px must be finite");
  if (!(reject_sigmas > 0) || !std::isfinite(reject_sigmas))
    bad("FitOptions::reject_sigmas must be > 0 (use a large value to keep every point)");
  if (max_iterations < 1) bad("FitOptions::max_iterations must be >= 1");
  if (jobs < 1) bad("FitOptions::jobs must be >= 1");
  try {
    tolerances.validate();
  } catch (const std::invalid_argument& e) {
    bad(std::string("FitOptions::") + e.what());
  }
}

FitResult calibrate(const Dataset& data, const FitOptions& opt) {
  return calibrate(data, opt, {}, nullptr);
}

FitResult calibrate(const Dataset& declared, const FitOptions& opt, const std::vector<ModelKind>& kinds,
                    std::vector<BaselineFit>* baselines) {
  for (ModelKind k : kinds)
    if (k != ModelKind::Dumay && k != ModelKind::PerView)
      throw std::invalid_argument("calibrate: a baseline is dumay or per-view, not " +
                                  std::string(model_kind_name(k)));
  if (!kinds.empty() && !baselines) throw std::invalid_argument("calibrate: baselines is null");
  const auto t_start = std::chrono::steady_clock::now();
  opt.validate();
  // A declared mirrored read-out: the points go into the proper frame before anything else,
  // so that every check and the model see a proper camera (build_model records the flip).
  const Dataset data = in_proper_frame(declared);
  if (data.phantom.empty()) throw FitError("the dataset has no phantom control points");
  if (const std::string why = degenerate_phantom_reason(data); !why.empty())
    throw FitError("phantom: " + why);
  const auto sids = motion_sids(data, opt.tolerances);
  if (sids.empty())
    throw FitError("the dataset has no motion views (setup \"motion\"): nothing to calibrate");
  const bool plate = has_plate_series(data, opt.tolerances);
  int n_main = 0;
  double sid_main = 0;
  for (const auto& s : sids)
    if (s.second > n_main) {
      n_main = s.second;
      sid_main = s.first;
    }

  FitContext ctx(data, opt);
  ModelKind kind;
  bool try_flex = false;
  if (opt.kind == ModelKind::Flex) {
    kind = plate || sids.size() >= 2 ? ModelKind::M3 : ModelKind::M2;
    try_flex = true;
    ctx.note(std::string("model flex: over m") + (kind == ModelKind::M3 ? "3 (" : "2 (") +
             (kind == ModelKind::M3 ? "the focal law is known" : "one SID, no plate series") +
             ")");
  } else if (opt.kind) {
    kind = *opt.kind;
    if (kind == ModelKind::M3 && !plate && sids.size() < 2)
      throw FitError(
          "model m3 needs the focal law f = k (sid + delta): add a plate-on-detector series "
          "(>= 3 SIDs, MODEL.md (28)-(31)) or motion views at >= 2 SIDs, or choose m1/m2");
  } else if (plate || sids.size() >= 2) {
    kind = ModelKind::M3;
    ctx.note(std::string("model m3 chosen: ") +
             (plate ? "a plate-on-detector series is present" : "motion views at several SIDs"));
  } else if (n_main >= 2 * opt.cv_folds && n_main >= 10) {
    kind = ModelKind::M2;
    ctx.note("model m2 chosen: one SID, " + std::to_string(n_main) +
             " orientations are enough for cross-validation of the u0/v0 polynomials");
  } else {
    kind = ModelKind::M1;
    ctx.note("model m1 chosen: one SID and only " + std::to_string(n_main) +
             " orientations (too few for cross-validated u0/v0 polynomials)");
  }
  if (sids.size() > 1 && kind != ModelKind::M3 && kind != ModelKind::Dumay)
    ctx.note("motion views at " + std::to_string(sids.size()) + " SIDs: model " +
             model_kind_name(kind) + " uses the " + std::to_string(n_main) +
             " views at SID " + decimals(sid_main, 1) + " mm only");

  if (!opt.kind && opt.flex_auto && (kind == ModelKind::M2 || kind == ModelKind::M3))
    try_flex = true;

  check_blob_limits(data, kind, sid_main, opt.tolerances);

  if (data.flipped_from != Readout::Proper)
    ctx.note(std::string("read-out declared ") + readout_name(data.flipped_from) +
             ": the points were flipped into the proper frame (u right, v down) for the fit; "
             "the model records the read-out and evaluates to the image as read out");
  // A baseline's own kind has its own blob limits (its calibrate() would have refused).
  std::vector<BaselineRequest> requests;
  for (ModelKind k : kinds) {
    BaselineRequest r{k, {}};
    try {
      check_blob_limits(data, k, sid_main, opt.tolerances);
    } catch (const FitError& e) {
      r.refused = e.what();
    }
    requests.push_back(r);
  }
  FitResult res = ctx.run(kind, sid_main, try_flex, requests, baselines);
  // The main fit's own time: the baselines after it have theirs.
  res.seconds = std::chrono::duration<double>(ctx.main_done() - t_start).count();
  return res;
}

}  // namespace carm::fit
