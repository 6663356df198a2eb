// calibrate()'s model-by-model flow: M1 first (every model starts from it), then the model
// asked for, then the report (covariance, axis check, uncertainty, the Model for the blob).
#include <algorithm>
#include <cmath>
#include <cstring>
#include <ctime>
#include <future>
#include <numeric>
#include <sstream>

#include "calib/fit_finish.hpp"
#include "calib/fit_tools.hpp"
#include "init/initialize.hpp"
#include "init/input_checks.hpp"

namespace carm::fit {

// initialize() found no two views of one alpha with betas a degree or more apart, so it held
// r. The solve holds it too: a drift of a fraction of a degree (the CONRAD run's secondary
// moves 0.9 deg) otherwise places the source circle anywhere, even at a negative radius.
void FitContext::hold_r_if_not_estimated(const InitResult& init, Fit* fit) {
  if (!init.r_held) return;
  ChainProblem tmp(&fit->data, fit->cfg, fit->state);
  std::vector<bool> mk = tmp.mask({"r"});
  if (fit->fixed.size() == mk.size())
    for (std::size_t i = 0; i < mk.size(); ++i) mk[i] = mk[i] || fit->fixed[i];
  fit->fixed = mk;
  HeldParam h;
  h.index = tmp.block("r").first;
  h.name = "r";
  h.why = "no two views of one alpha have betas 1 deg or more apart: r cannot be estimated; "
          "held at the initial value " + decimals(fit->state.kin.r, 1) + " mm";
  fit->held.push_back(h);
}

// f pitch ~ SID for the motion views at other SIDs than the initialised ones: each view's
// pose from the initial chain (it does not depend on the SID), then its own f, u0, v0 by
// linear least squares (u = f x / z + u0, v = f y / z + v0).
void FitContext::check_other_sids(const InitResult& init, double sid_main) {
  // The views usable_motion_views(data_, 0, true, ...) adds to init.views, each judged once.
  // initialize() names the degenerate views at its SID; these are the others'.
  std::vector<ViewFocal> extra;
  for (int j = 0; j < static_cast<int>(data_.views.size()); ++j) {
    const DatasetView& v = data_.views[j];
    if (v.setup != Setup::Motion || std::fabs(v.sid_mm - sid_main) <= opt_.tolerances.same_sid_mm)
      continue;
    const std::string why = degenerate_view_reason(data_, j);
    if (!why.empty()) {
      note("init: " + describe_view_in_file(data_, j) + " skipped as degenerate: " + why);
      continue;
    }
    const Mat4 T = T_w_cam(init.kin, v.alpha_deg, v.beta_deg);
    const Mat3 R = T.topLeftCorner<3, 3>().transpose();
    const Vec3 t = -R * T.topRightCorner<3, 1>();
    Eigen::MatrixXd A(2 * v.points.size(), 3);
    Eigen::VectorXd b(2 * v.points.size());
    int n = 0;
    for (const ImagePoint& p : v.points) {
      const auto it = data_.phantom.find(p.id);
      if (it == data_.phantom.end()) continue;
      const Vec3 Xc = R * it->second + t;
      A.row(2 * n) << Xc.x() / Xc.z(), 1, 0;
      A.row(2 * n + 1) << Xc.y() / Xc.z(), 0, 1;
      b(2 * n) = p.u;
      b(2 * n + 1) = p.v;
      ++n;
    }
    if (n < opt_.tolerances.min_points_per_view) continue;  // as usable_motion_views
    const Eigen::Vector3d x = A.topRows(2 * n).colPivHouseholderQr().solve(b.head(2 * n));
    extra.push_back({j, x(0)});
  }
  if (extra.empty()) return;
  PoseSet ps;
  ps.views = init.views;
  ps.f_px = init.f_px;
  std::vector<std::string> found;
  try {
    const std::string figures = check_focal_against_sid(data_, ps, extra, opt_.accept_poor_fit, &found);
    note("init: views at other SIDs: " + figures);
  } catch (const ImplausibleInputError& e) {
    throw FitError(e.what());
  }
  for (const std::string& n : found) note("init: " + n);
}

FitResult FitContext::run(ModelKind kind, double sid_main, bool try_flex,
                          const std::vector<BaselineRequest>& baselines,
                          std::vector<BaselineFit>* baselines_out) {
  auto progress = [&](const std::string& s, double f) {
    if (opt_.progress) opt_.progress(s, f);
  };
  progress("init", 0.0);
  InitResult init;
  InitOptions io;
  io.tolerances = opt_.tolerances;
  io.physics_checks = true;
  io.physics_as_notes = opt_.accept_poor_fit;
  try {
    init = initialize(data_, sid_main, io);
  } catch (const ImplausibleInputError& e) {
    throw FitError(e.what());
  } catch (const InitError& e) {
    throw FitError(std::string("cannot find a starting point: ") + e.what());
  }
  for (const std::string& n : init.notes) note("init: " + n);
  check_other_sids(init, sid_main);

  std::vector<ViewKey> keys;
  for (int i : init.views) keys.push_back({data_.views[i].alpha_deg, data_.views[i].beta_deg,
                                           data_.views[i].sid_mm});
  const AnglePoly frame1 = poly_frame(keys, 0);

  progress("m1", 0.1);
  Fit m1;
  m1.data = build_chain_data(data_, init.views, frame1, 0, 0);
  m1.cfg.focal = FocalKind::Fixed;
  m1.cfg.pp_per_view = true;
  m1.state.kin = init.kin;
  m1.state.f = init.f_px;
  m1.state.pp = init.pp;
  hold_r_if_not_estimated(init, &m1);
  robust_fit(&m1, {{"r", "a", "p", "Eac"}, {}}, {}, "m1", true);

  // The Dumay baseline needs only m1: with a second thread it runs beside the rest.
  std::vector<BaselineFit> done(baselines.size());
  std::vector<std::future<BaselineFit>> beside(baselines.size());
  for (std::size_t b = 0; b < baselines.size(); ++b)
    if (opt_.jobs >= 2 && baselines[b].kind == ModelKind::Dumay)
      beside[b] = std::async(std::launch::async, [&, b] {
        return baseline(baselines[b], m1, init.views, frame1, sid_main, nullptr);
      });

  Fit final_fit;
  if (kind == ModelKind::M1 || kind == ModelKind::PerView) {
    final_fit = m1;
  } else if (kind == ModelKind::M2 || kind == ModelKind::M3) {
    progress("cv", 0.3);
    int du = std::max(opt_.deg_u, 0), dv = std::max(opt_.deg_v, 0);
    std::vector<double> cu, cv;
    cross_validate(m1, &du, &dv, &cu, &cv, frame1);
    Fit m;
    m.cfg.pp_per_view = false;
    m.cfg.deg_u = du;
    m.cfg.deg_v = dv;
    if (kind == ModelKind::M2) {
      m.data = build_chain_data(data_, init.views, frame1, du, dv);
      m.cfg.focal = FocalKind::Fixed;
      m.state.f = m1.state.f;
    } else {
      const std::vector<int> views = usable_motion_views(data_, 0, true, opt_.tolerances);
      // One polynomial frame for all SIDs: u0, v0 do not depend on the SID in M3.
      m.data = build_chain_data(data_, views, frame1, du, dv);
      m.cfg.focal = FocalKind::LinearSid;
      const auto sids = sid_groups(data_, views, opt_.tolerances);
      bool have_law = false;
      try {
        const FocalLaw law = estimate_focal_law(data_, opt_.tolerances);
        m.state.k = law.k_px_per_mm;
        m.state.delta = law.delta_mm;
        if (sids.size() < 2) {
          // (31) sees delta only through the plate-to-detector gap, so it is poorly
          // determined (tens of mm for a plate on the detector) while k is good to ~0.05%:
          // take k from the plate and delta from M1's f at the calibrated SID.
          double sigma = 0;
          m.state.delta = delta_from_focal(law, m1.state.f, sid_main, &sigma);
          note("delta " + decimals(m.state.delta, 2) + " mm from M1's f at SID " + decimals(sid_main, 1) +
               " and the plate's k (sigma " + decimals(sigma, 2) + " mm); (31) alone gave " +
               decimals(law.delta_mm, 2) + " +- " + decimals(law.sigma_delta_mm, 2) + " mm");
        }
        have_law = true;
        note("focal law from the plate series: k " + decimals(law.k_px_per_mm, 5) + " px/mm, delta " +
             decimals(law.delta_mm, 2) + " mm (" + std::to_string(law.n_sids) + " SIDs)");
      } catch (const InitError& e) {
        if (sids.size() < 2)
          throw FitError(std::string("model m3 needs the focal law and the plate series "
                                     "failed: ") + e.what());
        note(std::string("no usable plate series (") + e.what() +
             "): k and delta from the motion views at " + std::to_string(sids.size()) + " SIDs");
      }
      if (!have_law) {
        m.state.k = m1.state.f / sid_main;
        m.state.delta = 0;
      }
      if (sids.size() < 2) {
        note("motion views at one SID: f = k (sid + delta) there fixes only their product; "
             "k held at the plate-series value " + decimals(m.state.k, 5) + " px/mm, delta refined");
        const ChainProblem tmp(&m.data, m.cfg, m.state);
        m.fixed = tmp.mask({"k"});
        HeldParam h;
        h.index = tmp.block("k").first;
        h.name = "k";
        h.why = "motion views at one SID only: k and delta are not separable; k from "
                "the plate series, where (31) determines it well";
        m.held.push_back(h);
      }
    }
    m.state.kin = m1.state.kin;
    m.state.cu = cu;
    m.state.cv = cv;
    m.held.insert(m.held.end(), m1.held.begin(), m1.held.end());
    {
      ChainProblem tmp(&m.data, m.cfg, m.state);
      std::vector<bool> mk = tmp.mask({});
      const auto [kin_begin, kin_size] = tmp.block("kinematics");
      for (const HeldParam& h : m1.held)  // kinematic holds carry over
        if (h.index >= kin_begin && h.index < kin_begin + kin_size) mk[h.index] = true;
      if (!m.fixed.empty())
        for (std::size_t i = 0; i < mk.size(); ++i) mk[i] = mk[i] || m.fixed[i];
      m.fixed = mk;
    }
    progress(model_kind_name(kind), 0.5);
    robust_fit(&m, {{"E0", "r", "a", "p", "Eac"}, {}}, {}, model_kind_name(kind), true);
    final_fit = m;
    if (try_flex) {
      progress("flex", 0.6);
      Fit flex;
      if (fit_flex(m, model_kind_name(kind), &flex)) {
        final_fit = flex;
        kind = ModelKind::Flex;
      }
    }
  } else if (kind == ModelKind::Dumay) {
    progress("dumay", 0.5);
    final_fit = dumay_from_m1(m1, init.views, frame1);
  }

  FitResult res;
  progress("report", 0.8);
  PerViewSet cams;
  finish(final_fit, kind, sid_main, &res, nullptr, &cams);
  main_done_ = std::chrono::steady_clock::now();
  if (!baselines.empty()) {
    progress("baselines", 0.9);
    // The main fit's per-view cameras are m1's when the main fit is m1 itself.
    const bool same = kind == ModelKind::M1 || kind == ModelKind::PerView;
    for (std::size_t b = 0; b < baselines.size(); ++b)
      done[b] = beside[b].valid() ? beside[b].get()
                                  : baseline(baselines[b], m1, init.views, frame1, sid_main,
                                             same ? &cams : nullptr);
    *baselines_out = std::move(done);
  }
  progress("done", 1.0);
  return res;
}

FitContext::Fit FitContext::dumay_from_m1(const Fit& m1, const std::vector<int>& views,
                                        const AnglePoly& frame1) {
  Fit d;
  d.data = build_chain_data(data_, views, frame1, 0, 0);
  d.cfg.focal = FocalKind::Fixed;
  d.cfg.pp_per_view = false;
  d.cfg.tie_p_to_r = true;
  d.state.kin = m1.state.kin;
  d.state.kin.a = Vec3(0, m1.state.kin.a.y() >= 0 ? 1.0 : -1.0, 0);
  d.state.kin.E0_R = m1.state.kin.E0_R * m1.state.kin.Eac;
  d.state.kin.Eac = Mat3::Identity();
  d.state.f = m1.state.f;
  Eigen::Vector2d mean = Eigen::Vector2d::Zero();
  for (const auto& pp : m1.state.pp) mean += pp;
  mean /= std::max<std::size_t>(1, m1.state.pp.size());
  d.state.cu = {mean.x()};
  d.state.cv = {mean.y()};
  // No hold of r here: with p = (0, 0, r) the alpha rotation places O, beta or not.
  robust_fit(&d, {{"r", "f", "u0", "v0"}, {}}, {"a", "Eac"}, "dumay", true);
  note("dumay: the ideal model (alpha axis = ref y with the sense of the data, through "
       "O = (0, 0, r); Eac = I; constant f, u0, v0); only E0, r, f, u0, v0 fitted");
  return d;
}

void FitContext::finish(const Fit& fit_in, ModelKind kind, double sid_main, FitResult* res,
                        const PerViewSet* known, PerViewSet* used, bool figures_only) {
  Fit fit = fit_in;
  ChainProblem prob(&fit.data, fit.cfg, fit.state);
  recheck_identifiability(kind, &fit, &prob);
  int flex_held = 0;
  const auto [flex_off, flex_n] = prob.block("flex");
  // One note per reason, naming its terms (a one-axis run holds some twenty u0/v0 terms for
  // the same reason; the parameter table lists each).
  std::vector<std::pair<std::string, std::vector<std::string>>> by_reason;
  static constexpr const char* kNamePlace = "\x01";
  for (const HeldParam& h : fit.held) {
    if (h.index >= flex_off && h.index < flex_off + flex_n) {
      ++flex_held;  // one line for all of them below; each is in the parameter table
      continue;
    }
    // The reason with the term's own name taken out ("... do not depend on u0[2]").
    std::string why = h.why;
    const std::size_t at = why.rfind(h.name);
    if (at != std::string::npos) why.replace(at, h.name.size(), kNamePlace);
    auto it = std::find_if(by_reason.begin(), by_reason.end(),
                           [&](const auto& r) { return r.first == why; });
    if (it == by_reason.end()) it = by_reason.insert(by_reason.end(), {why, {}});
    it->second.push_back(h.name);
  }
  constexpr std::size_t kNamesListed = 6;
  for (auto& [why, names] : by_reason) {
    const std::size_t at = why.find(kNamePlace);
    if (at != std::string::npos)
      why.replace(at, std::strlen(kNamePlace), names.size() == 1 ? names[0] : "them");
    std::string list;
    for (std::size_t i = 0; i < names.size() && i < kNamesListed; ++i)
      list += (i ? ", " : "") + names[i];
    if (names.size() > kNamesListed)
      list += " and " + std::to_string(names.size() - kNamesListed) + " more";
    note("held " + list +
         (names.size() == 1
              ? " at its starting value: "
              : " (" + std::to_string(names.size()) + " terms) at their starting values: ") +
         why);
  }
  if (flex_held > 0)
    note("held " + std::to_string(flex_held) + " flex terms at 0 (constant pose and focal "
         "terms, which the rigid chain and the focal law already express, terms the "
         "calibrated orientations do not excite, and directions the phantom cannot see; each "
         "with its reason in the parameter table)");

  // Per-view cameras: the model for PerView, the quality gate's baseline and the axis
  // check's input for all (neither of which figures_only reports).
  PerViewSet pv;
  if (known)
    pv = *known;
  else if (!figures_only || kind == ModelKind::PerView)
    pv.cams = per_view_fits(fit, &pv.active);
  const std::vector<PerViewCamera>& cams = pv.cams;
  const std::vector<bool>& pv_active = pv.active;
  std::vector<Eigen::Vector2d> r_pv;
  if (!cams.empty()) {
    r_pv = per_view_residuals(fit.data, cams);
    res->per_view_rms_px = rms_of_active(r_pv, pv_active);
  }
  if (kind == ModelKind::PerView) {
    note("per-view: each view has its own E (6) and u0, v0; f is held at the M1 value " +
         decimals(fit.state.f, 2) + " px because a single planar view cannot separate f from "
         "the distance to the board");
    residual_figures(fit.data, r_pv, pv_active, res);
  } else {
    residual_figures(fit.data, residuals(prob), fit.active, res);
  }

  solve::Covariance cov;
  if (!figures_only) {
    cov = solve::covariance(prob, solve_options(fit));
    if (!cov.ok) note("the covariance could not be computed (singular normal matrix)");
  }
  const int nviews = static_cast<int>(fit.data.views.size());
  if (kind == ModelKind::PerView) {
    res->n_params = 8 * nviews;  // 6 pose + u0, v0 per view
  } else {
    int n_free = prob.local_dim() * nviews;
    for (int i = 0; i < prob.global_dim(); ++i) n_free += fit.fixed.empty() || !fit.fixed[i];
    res->n_params = n_free;
    if (!figures_only) res->params = parameter_table(prob, cov, fit.held);
  }
  if (!figures_only) res->axis_check = axis_check(fit.data, prob.state().kin, cams, opt_.tolerances);
  if (kind != ModelKind::PerView && cov.ok) {
    res->uncertainty = projection_uncertainty(prob, cov, sid_main);
    if (prob.local_dim() == 2)
      note("projection uncertainty of m1 away from the calibrated views uses the nearest "
           "view's principal point (as the runtime does)");
  }

  res->model = build_model(kind, prob, data_, sid_main, cams, opt_.tolerances, &notes_);
  Metadata& meta = res->model.meta;
  meta.rms_px = res->rms_px;
  meta.mean_px = res->mean_px;
  meta.max_px = res->max_px;
  meta.n_points = static_cast<std::uint32_t>(res->n_points);
  meta.n_rejected = static_cast<std::uint32_t>(res->rejected.size());
  meta.seed = opt_.seed;
  meta.dataset_sha256 = opt_.dataset_sha256;

  refuse_implausible(kind, *res);
  if (!res->rejected.empty())
    note(std::to_string(res->rejected.size()) + " points rejected beyond " +
         decimals(opt_.reject_sigmas, 1) + " robust sigmas (1.4826 MAD)");
  if (kind != ModelKind::PerView) {
    const std::string edge = edge_rejection_note(fit.data, fit.active, data_.width, data_.height);
    if (!edge.empty()) note(edge);
  }
  if (!figures_only) quality_gate(kind, res);
  res->log = log_;
  res->cv = cv_rows_;
  res->flex_cv = flex_cv_rows_;
  res->notes = notes_;
  if (used) *used = std::move(pv);
}

// After the fit: the same identifiability check at the solution; a new undetermined
// direction (rare: the init looked fine) is held and the model refitted.
void FitContext::recheck_identifiability(ModelKind kind, Fit* fit, ChainProblem* prob) {
  std::vector<bool> m = fit->fixed;
  std::vector<HeldParam> extra;
  hold_undetermined(*prob, solve_options(*fit), &m, &extra, design_words(fit->data));
  if (extra.empty()) return;
  for (const HeldParam& h : extra) note("held after the fit: " + h.name + " (" + h.why + ")");
  fit->held.insert(fit->held.end(), extra.begin(), extra.end());
  fit->fixed = m;
  stage_ = std::string(model_kind_name(kind)) + ".held";
  solve::solve(*prob, solve_options(*fit));
  fit->state = prob->state();
}

// Never hand back a model that explains a minority of the data, or a negative radius:
// both mean the data and the model kind disagree, not that the points are outliers.
void FitContext::refuse_implausible(ModelKind kind, const FitResult& res) const {
  const std::size_t n_all = res.rejected.size() + static_cast<std::size_t>(res.n_points);
  if (2 * res.rejected.size() > n_all)
    throw FitError("model " + std::string(model_kind_name(kind)) + " rejected " +
                   std::to_string(res.rejected.size()) + " of " + std::to_string(n_all) +
                   " points: the data does not follow this model (check that the angles are "
                   "continuous, e.g. not wrapped at +-180 deg, and that the SIDs are right)");
  const Model& m = res.model;
  if (kind != ModelKind::PerView && !(m.kin.r > 0))
    throw FitError("the fitted source-circle radius r = " + decimals(m.kin.r, 1) +
                   " mm is not positive: the beta range (" + decimals(m.domain.beta_min_deg, 2) +
                   " .. " + decimals(m.domain.beta_max_deg, 2) +
                   " deg) is too narrow to place the beta axis; acquire views over a wider "
                   "beta range, or set beta constant so that r is held");
}

void FitContext::quality_gate(ModelKind kind, FitResult* res) {
  const double pv = res->per_view_rms_px, rms = res->rms_px;
  // The part of the model's RMS that its own per-view cameras explain away.
  const double excess = std::sqrt(std::max(0.0, rms * rms - pv * pv));
  const double limit = std::max(kGateExcessFloorPx, kGateExcessRatio * pv);
  std::string why;
  // Dumay is the ideal model, compared against, not gated by its distance to per-view.
  const bool excess_refused =
      kind != ModelKind::PerView && kind != ModelKind::Dumay && excess > limit;
  const bool noise = !excess_refused && pv > kGateNoisePx;
  if (excess_refused)
    why = "model " + std::string(model_kind_name(kind)) + " leaves " + decimals(rms, 2) +
          " px rms where per-view cameras (own pose and principal point, f " +
          "held) leave " + decimals(pv, 2) + " px on the same points: an excess of " +
          decimals(excess, 2) + " px, above the limit max(" + decimals(kGateExcessFloorPx, 1) + " px, " +
          decimals(kGateExcessRatio, 1) + " x per-view) = " + decimals(limit, 2) + " px";
  else if (noise)
    why = "even per-view cameras (own pose and principal point) leave " + decimals(pv, 2) +
          " px rms, above the " + decimals(kGateNoisePx, 1) + " px a pinhole camera leaves on "
          "detected points";
  if (why.empty()) {
    note(std::string(kind == ModelKind::Dumay ? "quality gate (noise test only for the ideal "
                                                "dumay model) passed"
                                              : "quality gate passed") + ": rms " + decimals(rms, 3) + " px, per-view cameras " + decimals(pv, 3) +
         " px, excess " + decimals(excess, 3) + " px (limit " + decimals(limit, 2) + " px)");
    return;
  }
  // Angles cannot spoil per-view cameras: when even they fail, the phantom or the images do.
  why += noise ? "; likeliest causes, in order: a phantom file that is not the one imaged "
                 "(or mislabelled points), image distortion (image intensifier: detect with "
                 "--dewarp)"
               : "; likeliest causes, in order: angles in radians or in the wrong field, alpha "
                 "and beta swapped, a phantom file that is not the one imaged (or in other "
                 "units), image distortion (image intensifier: detect with --dewarp)";
  res->gate_passed = false;
  res->gate_reason = why;
  if (!opt_.accept_poor_fit) throw QualityGateError("quality gate: " + why);
  note("quality gate refused the fit and --accept-poor-fit accepted it: " + why);
}

}  // namespace carm::fit
