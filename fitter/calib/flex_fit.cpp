// The flex model (MODEL.md "Beyond the paper: flex"): the rigid base fit (M2 or M3) plus
// smooth corrections of the camera pose, the focal length, aspect and skew. Which basis,
// which order and which channels is decided by cross-validation over whole orientations,
// with the base itself as one of the candidates, so that a flex model is never chosen
// where it predicts held-out views worse than the rigid chain.
#include "calib/fit_tools.hpp"

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>

namespace carm::fit {

namespace {

// A coefficient of this size costs as much as one pixel of residual (ChainProblem::prior).
// Sizes a real gantry's bending does not reach (MODEL.md: millimetres, tenths of a degree),
// so the prior only pins what the data cannot see (a planar board sees 8 of 11 camera DOF).
constexpr double kPriorRotRad = 1e-2, kPriorTransMm = 10.0, kPriorFocal = 5e-2;
constexpr double kPriorAspect = 1e-2, kPriorSkewPx = 10.0;

// A basis term whose values over the calibrated views, after removing what the terms kept
// before it explain, vary by less than this (rms; the terms are O(1) by construction) is
// held: its coefficient would follow noise, e.g. terms in beta when beta barely moves.
constexpr double kMinExcitation = 0.05;

// A flex candidate must beat the base by this factor at held-out views to be chosen.
constexpr double kFlexGain = 0.99;

// Relative eigenvalue of the column-scaled normal matrix (prior off) below which flex
// directions are held. Measured: a planar board on the paper's grid leaves flex directions
// at 1e-12..3e-10 (translation against rotation, linear translation against r), while the
// weakest determined ones, with a 3-D lattice or the board, are at 2e-7..7e-7.
constexpr double kFlexIdentifiability = 1e-8;

constexpr int kFlexFolds = 5;
// Cross-validation fits use this many points of each view (evenly spread): the held-out
// error of a smooth model is measured as well on a sixth of a 27 x 27 board, at a fraction
// of the cost; the chosen candidate is then fitted on every point.
constexpr int kCvPointsPerView = 60;
constexpr int kCvIterations = 30;
constexpr int kMaxPolyOrder = 6;

struct Candidate {
  std::string name;
  FlexBasis basis;
  std::array<int, kFlexChannels> terms{};
};

// Greedy pivoted Gram-Schmidt over the basis columns (one row per view): the terms kept, in
// order of decreasing remaining variation; the others are held.
std::vector<bool> excited_terms(const FlexBasis& b, const ChainData& d) {
  const int nb = b.term_count(), nv = static_cast<int>(d.views.size());
  Eigen::MatrixXd A(nv, nb);
  for (int j = 0; j < nv; ++j) {
    const std::vector<double> t = b.eval(d.views[j].alpha_deg, d.views[j].beta_deg);
    for (int k = 0; k < nb; ++k) A(j, k) = t[k];
  }
  std::vector<bool> kept(nb, false);
  for (int round = 0; round < nb; ++round) {
    int best = -1;
    double best_rms = 0;
    for (int k = 0; k < nb; ++k) {
      if (kept[k]) continue;
      const double rms = A.col(k).norm() / std::sqrt(std::max(1, nv));
      if (rms > best_rms) {
        best_rms = rms;
        best = k;
      }
    }
    if (best < 0 || best_rms < kMinExcitation) break;
    kept[best] = true;
    const Eigen::VectorXd q = A.col(best).normalized();
    for (int k = 0; k < nb; ++k)
      if (!kept[k]) A.col(k) -= q * q.dot(A.col(k));
    A.col(best).setZero();
  }
  return kept;
}

// All control points within kPlanarMm of one plane (rms): a board. Measured on the real
// Artis run (docs/realdata.md, P3): with the board, smooth pose, focal or aspect/skew terms
// reproduce the board's points to the noise yet miss the 3-D camera by 2-17 px at held-out
// views (8 of each view's 11 camera DOF are seen), and cross-validation on the board's own
// points cannot tell; constant aspect and skew alone gain (1.03 -> 0.90 px, 1.26 -> 0.58 px).
constexpr double kPlanarMm = 1.0;

bool planar_phantom(const ChainData& d) {
  if (d.X.size() < 4) return true;
  Vec3 mean = Vec3::Zero();
  for (const Vec3& x : d.X) mean += x;
  mean /= static_cast<double>(d.X.size());
  Mat3 C = Mat3::Zero();
  for (const Vec3& x : d.X) C += (x - mean) * (x - mean).transpose();
  C /= static_cast<double>(d.X.size());
  const Eigen::SelfAdjointEigenSolver<Mat3> es(C);
  return std::sqrt(std::max(0.0, es.eigenvalues()(0))) < kPlanarMm;
}

std::vector<Candidate> candidates(const ChainData& d, const Kinematics& kin, bool planar) {
  std::vector<ViewKey> keys;
  for (const ChainView& v : d.views) keys.push_back({v.alpha_deg, v.beta_deg, v.sid_mm});
  const AnglePoly frame = poly_frame(keys, 0);
  std::vector<Candidate> out;
  Candidate k;
  k.name = "aspect+skew";
  k.basis.kind = FlexBasisKind::Poly;
  k.basis.order = 0;
  k.terms[kFlexAspect] = k.terms[kFlexSkew] = 1;
  out.push_back(k);
  if (planar) return out;
  for (const FlexBasisKind kind : {FlexBasisKind::Gravity, FlexBasisKind::Poly})
    for (int order = 1; order <= (kind == FlexBasisKind::Poly ? kMaxPolyOrder : 2); ++order) {
      Candidate c;
      c.basis.kind = kind;
      c.basis.order = order;
      c.basis.alpha_c = frame.alpha_c;
      c.basis.alpha_s = frame.alpha_s;
      c.basis.beta_c = frame.beta_c;
      c.basis.beta_s = frame.beta_s;
      // The reference orientation is the vertical beam: gravity along the ref z axis (a
      // tilt of the stand is absorbed by the linear terms to first order).
      c.basis.gravity_ref = Vec3::UnitZ();
      c.basis.gravity_axis = kin.a.normalized();
      c.name = std::string(kind == FlexBasisKind::Gravity ? "gravity order " : "poly degree ") +
               std::to_string(order);
      const int nb = c.basis.term_count();
      for (int ch = 0; ch < kFlexChannels; ++ch) c.terms[ch] = nb;
      out.push_back(c);
    }
  return out;
}

}  // namespace

void FitContext::fold_errors(const Fit& start, const std::vector<int>& fold, double* mean,
                             double* rms) {
  const int folds = *std::max_element(fold.begin(), fold.end()) + 1;
  double sum = 0, sum2 = 0;
  long n = 0;
  const QuietScope quiet(quiet_);  // no iteration log for the fold fits
  for (int f = 0; f < folds; ++f) {
    std::vector<int> train, test;
    for (int j = 0; j < static_cast<int>(fold.size()); ++j) (fold[j] == f ? test : train).push_back(j);
    Fit t = start;
    t.data = chain_subset(start.data, train, start.active, &t.active);
    ChainProblem prob(&t.data, t.cfg, t.state);
    solve::SolveOptions so = solve_options(t);
    so.max_iterations = std::min(so.max_iterations, kCvIterations);
    solve::solve(prob, so);
    std::vector<bool> test_active;
    const ChainData held = chain_subset(start.data, test, start.active, &test_active);
    const ChainProblem hp(&held, t.cfg, prob.state());
    const std::vector<Eigen::Vector2d> r = residuals(hp);
    for (std::size_t i = 0; i < r.size(); ++i)
      if (test_active[i]) {
        const double e = r[i].norm();
        sum += e;
        sum2 += e * e;
        ++n;
      }
  }
  *mean = n ? sum / n : std::numeric_limits<double>::infinity();
  *rms = n ? std::sqrt(sum2 / n) : std::numeric_limits<double>::infinity();
}

bool FitContext::fit_flex(const Fit& base, const std::string& base_name, Fit* out) {
  const int nv = static_cast<int>(base.data.views.size());
  const int folds = std::min(kFlexFolds, nv);
  if (folds < 3) {
    note("flex: too few orientations (" + std::to_string(nv) + ") to cross-validate flex terms; "
         "model " + base_name + " kept");
    return false;
  }
  const std::vector<int> fold = orientation_folds(nv, folds, opt_.seed);
  std::vector<int> all(nv);
  for (int j = 0; j < nv; ++j) all[j] = j;
  Fit cv_base = base;
  cv_base.data = chain_subset(base.data, all, base.active, &cv_base.active, kCvPointsPerView);
  FlexCvRow base_row;
  base_row.candidate = base_name;
  fold_errors(cv_base, fold, &base_row.heldout_mean_px, &base_row.heldout_rms_px);
  flex_cv_rows_.push_back(base_row);

  const double scale[kFlexChannels] = {kPriorRotRad, kPriorRotRad, kPriorRotRad,
                                       kPriorTransMm, kPriorTransMm, kPriorTransMm,
                                       kPriorFocal, kPriorAspect, kPriorSkewPx};
  int best = -1;
  double best_err = base_row.heldout_mean_px * kFlexGain;
  std::vector<Fit> fits;
  // Each basis climbs its orders while every step gains kFlexGain at held-out views.
  std::map<FlexBasisKind, double> ladder_err;
  std::map<FlexBasisKind, bool> ladder_stopped;
  const bool planar = planar_phantom(base.data);
  if (planar)
    note("flex: the phantom is planar, which shows 8 of each view's 11 camera DOF: smooth "
         "pose, focal and aspect/skew terms would follow what it cannot see, so only a "
         "constant aspect and skew are tried (docs/model.md, \"Flex\")");
  for (const Candidate& c : candidates(base.data, base.state.kin, planar)) {
    const bool ladder = c.basis.order >= 1;
    if (ladder && opt_.flex_basis && c.basis.kind != *opt_.flex_basis) continue;
    if (ladder && ladder_stopped[c.basis.kind]) continue;
    if (ladder && !ladder_err.count(c.basis.kind)) ladder_err[c.basis.kind] = base_row.heldout_mean_px;
    Fit f = cv_base;
    f.cfg.flex_basis = c.basis;
    f.cfg.flex_terms = c.terms;
    for (int ch = 0; ch < kFlexChannels; ++ch) f.cfg.flex_prior_scale[ch] = scale[ch];
    ChainProblem prob(&f.data, f.cfg, f.state);
    f.state = prob.state();  // zero flex coefficients, sized
    // The base's holds, then what the flex terms cannot add: a constant rotation is Eac's,
    // a constant translation the chain's (E0, a, p, r), a constant focal change the focal
    // law's; terms the calibrated orientations do not excite.
    std::vector<bool> fixed = prob.mask({});
    for (std::size_t i = 0; i < base.fixed.size(); ++i) fixed[i] = fixed[i] || base.fixed[i];
    const std::vector<bool> excited = excited_terms(c.basis, base.data);
    std::string unexcited;
    for (int t = 0; t < c.basis.term_count(); ++t)
      if (!excited[t]) unexcited += (unexcited.empty() ? "" : ", ") + c.basis.term_name(t);
    const std::vector<std::string> names = prob.names();
    for (int ch = 0; ch < kFlexChannels; ++ch) {
      const auto [off, n] = prob.block(std::string("flex.") + flex_channel_name(ch));
      for (int t = 0; t < n; ++t) {
        const bool constant = t == 0 && ch != kFlexAspect && ch != kFlexSkew;
        if (!constant && excited[t]) continue;
        fixed[off + t] = true;
        HeldParam h;
        h.index = off + t;
        h.name = names[off + t];
        h.why = constant ? (ch <= kFlexTZ ? "a constant pose correction is the rigid chain's "
                                            "(Eac, E0, a, p, r)"
                                          : "a constant focal change is the focal law's")
                         : "the term is not excited by the calibrated orientations";
        f.held.push_back(h);
      }
    }
    // Directions the phantom cannot see: with a planar board, e.g. a translation across
    // the beam against a rotation, each smooth in the angles. Found with the prior off, so
    // that the prior's pull does not hide them; flex terms are held before chain ones.
    {
      ChainConfig bare = f.cfg;
      bare.flex_prior_scale.fill(0.0);
      const ChainProblem bp(&f.data, bare, f.state);
      solve::SolveOptions so = solve_options(f);
      std::vector<HeldParam> weak;
      hold_undetermined(bp, so, &fixed, &weak, "", kFlexIdentifiability, true);
      for (HeldParam& h : weak) {
        h.why = "not determined by this phantom and these orientations (" + h.why + ")";
        f.held.push_back(h);
      }
    }
    f.fixed = fixed;
    int n_free = 0;
    const auto [foff, fn] = prob.block("flex");
    for (int i = foff; i < foff + fn; ++i) n_free += !fixed[i];
    if (n_free == 0) continue;
    FlexCvRow row;
    row.candidate = c.name;
    row.n_params = n_free;
    fold_errors(f, fold, &row.heldout_mean_px, &row.heldout_rms_px);
    if (!unexcited.empty() && c.basis.order > 0)
      note("flex " + c.name + ": terms " + unexcited + " held at 0: over the calibrated "
           "orientations they vary by less than " + decimals(kMinExcitation, 2) + " beyond what the "
           "other terms explain, so the data cannot determine them");
    flex_cv_rows_.push_back(row);
    fits.push_back(f);
    if (ladder) {
      if (row.heldout_mean_px < ladder_err[c.basis.kind] * kFlexGain)
        ladder_err[c.basis.kind] = row.heldout_mean_px;
      else
        ladder_stopped[c.basis.kind] = true;
    }
    if (row.heldout_mean_px < best_err) {
      best_err = row.heldout_mean_px;
      best = static_cast<int>(fits.size()) - 1;
    }
  }
  std::string table;
  for (const FlexCvRow& r : flex_cv_rows_)
    table += (table.empty() ? "" : "; ") + r.candidate + " " + decimals(r.heldout_mean_px, 4) + " px";
  if (best < 0) {
    flex_cv_rows_.front().chosen = true;
    note("flex: no candidate beats " + base_name + " by " + decimals(100 * (1 - kFlexGain), 0) +
         "% at held-out orientations (" + std::to_string(folds) + "-fold, whole orientations: " +
         table + "); model " + base_name + " kept");
    return false;
  }
  // fits[k] is the (k + 1)-th row after the base's.
  flex_cv_rows_[best + 1].chosen = true;
  note("flex " + flex_cv_rows_[best + 1].candidate + " chosen by " + std::to_string(folds) +
       "-fold cross-validation over whole orientations (held-out mean: " + table + ")");
  // The winner on every point, with the robust rounds of the other models.
  Fit f = fits[best];
  f.data = base.data;
  f.active = base.active;
  f.state = base.state;  // the flex coefficients start at 0 (ChainProblem sizes them)
  robust_fit(&f, {{}}, {}, "flex(" + flex_cv_rows_[best + 1].candidate + ")", false);
  *out = f;
  return true;
}

}  // namespace carm::fit
