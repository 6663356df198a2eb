// calibrate()'s model-by-model flow: M1 first (every model starts from it), then the model
// asked for, then the report (covariance, axis check, uncertainty, the Model for the blob).
#include "calib/fit_tools.hpp"

#include "init/initialize.hpp"
#include "init/input_checks.hpp"
#include "truth/truth.hpp"

#include <algorithm>
#include <cmath>
#include <ctime>
#include <numeric>
#include <sstream>

namespace carm::fit {

namespace {

Vec3 rotation_vector(const Mat3& R) {
  const Eigen::AngleAxisd aa(R);
  return aa.angle() * aa.axis();
}

// World -> homogeneous px of view j of a problem at its current state.
Mat34 camera_of(const ChainProblem& p, const ChainView& v, int j) {
  const Mat4 T = T_w_cam(p.state().kin, v.alpha_deg, v.beta_deg);
  const Mat3 R = T.topLeftCorner<3, 3>().transpose();
  const Vec3 t = -R * T.topRightCorner<3, 1>();
  const double f = p.focal(v);
  const Eigen::Vector2d pp = p.principal_point(j);
  Mat3 K;
  K << f, 0, pp.x(), 0, f, pp.y(), 0, 0, 1;
  Mat34 P;
  P.leftCols<3>() = K * R;
  P.col(3) = K * t;
  return P;
}

class JacobianRows final : public solve::ResidualSink {
 public:
  JacobianRows(int ng, int nl) : ng_(ng), nl_(nl) {}
  void add(int, int, const double*, const double* Jg, const double* Jl) override {
    Eigen::MatrixXd g(2, ng_), l = Eigen::MatrixXd::Zero(2, std::max(nl_, 1));
    for (int r = 0; r < 2; ++r) {
      for (int c = 0; c < ng_; ++c) g(r, c) = Jg[r * ng_ + c];
      for (int c = 0; c < nl_; ++c) l(r, c) = Jl[r * nl_ + c];
    }
    G.push_back(g);
    L.push_back(l);
  }
  std::vector<Eigen::MatrixXd> G, L;

 private:
  int ng_, nl_;
};

}  // namespace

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
          "held at the initial value " + fmt(fit->state.kin.r, 1) + " mm";
  fit->held.push_back(h);
}

// f pitch ~ SID for the motion views at other SIDs than the initialised ones: each view's
// pose from the initial chain (it does not depend on the SID), then its own f, u0, v0 by
// linear least squares (u = f x / z + u0, v = f y / z + v0).
void FitContext::check_other_sids(const InitResult& init, double sid_main) {
  // The views usable_motion_views(data_, 0, true) adds to init.views, each judged once.
  // initialize() names the degenerate views at its SID; these are the others'.
  std::vector<ViewFocal> extra;
  for (int j = 0; j < static_cast<int>(data_.views.size()); ++j) {
    const DatasetView& v = data_.views[j];
    if (v.setup != Setup::Motion || std::fabs(v.sid_mm - sid_main) <= 0.5) continue;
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
    if (n < 8) continue;  // too few points of known id (usable_motion_views)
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

FitResult FitContext::run(ModelKind kind, double sid_main) {
  auto progress = [&](const std::string& s, double f) {
    if (opt_.progress) opt_.progress(s, f);
  };
  progress("init", 0.0);
  InitResult init;
  InitOptions io;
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

  Fit final_fit;
  std::vector<PerViewCamera> cams;
  if (kind == ModelKind::M1 || kind == ModelKind::PerView) {
    final_fit = m1;
  } else if (kind == ModelKind::M2 || kind == ModelKind::M3) {
    progress("cv", 0.3);
    int du = std::max(opt_.deg_u, 0), dv = std::max(opt_.deg_v, 0);
    std::vector<double> cu, cv;
    cross_validate(m1, &du, &dv, &cu, &cv, frame1);
    Fit m;
    if (kind == ModelKind::M2) {
      m.data = build_chain_data(data_, init.views, frame1, du, dv);
      m.cfg.focal = FocalKind::Fixed;
      m.state.f = m1.state.f;
    } else {
      const std::vector<int> views = usable_motion_views(data_, 0, true);
      // One polynomial frame for all SIDs: u0, v0 do not depend on the SID in M3.
      m.data = build_chain_data(data_, views, frame1, du, dv);
      m.cfg.focal = FocalKind::LinearSid;
      std::vector<double> sids;
      for (int i : views)
        if (std::none_of(sids.begin(), sids.end(),
                         [&](double s) { return std::fabs(s - data_.views[i].sid_mm) <= 0.5; }))
          sids.push_back(data_.views[i].sid_mm);
      bool have_law = false;
      try {
        const FocalLaw law = estimate_focal_law(data_);
        m.state.k = law.k_px_per_mm;
        m.state.delta = law.delta_mm;
        if (sids.size() < 2) {
          // (31) sees delta only through the plate-to-detector gap, so it is poorly
          // determined (tens of mm for a plate on the detector) while k is good to ~0.05%:
          // take k from the plate and delta from M1's f at the calibrated SID.
          double sigma = 0;
          m.state.delta = delta_from_focal(law, m1.state.f, sid_main, &sigma);
          note("delta " + fmt(m.state.delta, 2) + " mm from M1's f at SID " + fmt(sid_main, 1) +
               " and the plate's k (sigma " + fmt(sigma, 2) + " mm); (31) alone gave " +
               fmt(law.delta_mm, 2) + " +- " + fmt(law.sigma_delta_mm, 2) + " mm");
        }
        have_law = true;
        note("focal law from the plate series: k " + fmt(law.k_px_per_mm, 5) + " px/mm, delta " +
             fmt(law.delta_mm, 2) + " mm (" + std::to_string(law.n_sids) + " SIDs)");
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
        m.fixed = std::vector<bool>();  // set below, once the problem exists
        note("motion views at one SID: f = k (sid + delta) there fixes only their product; "
             "k held at the plate-series value " + fmt(m.state.k, 5) + " px/mm, delta refined");
      }
      m.cfg.deg_u = du;
      m.cfg.deg_v = dv;
      m.cfg.pp_per_view = false;
      ChainProblem tmp(&m.data, m.cfg, m.state);
      if (sids.size() < 2) {
        m.fixed = tmp.mask({"k"});
        HeldParam h;
        h.index = tmp.block("k").first;
        h.name = "k";
        h.why = "motion views at one SID only: k and delta are not separable; k from "
                "the plate series, where (31) determines it well";
        m.held.push_back(h);
      }
    }
    m.cfg.pp_per_view = false;
    m.cfg.deg_u = du;
    m.cfg.deg_v = dv;
    m.state.kin = m1.state.kin;
    m.state.cu = cu;
    m.state.cv = cv;
    m.held.insert(m.held.end(), m1.held.begin(), m1.held.end());
    {
      ChainProblem tmp(&m.data, m.cfg, m.state);
      std::vector<bool> mk = tmp.mask({});
      for (const HeldParam& h : m1.held)
        if (h.index < 14) mk[h.index] = true;  // kinematic holds carry over
      if (!m.fixed.empty())
        for (std::size_t i = 0; i < mk.size(); ++i) mk[i] = mk[i] || m.fixed[i];
      m.fixed = mk;
    }
    progress(model_kind_name(kind), 0.5);
    robust_fit(&m, {{"E0", "r", "a", "p", "Eac"}, {}}, {}, model_kind_name(kind), true);
    final_fit = m;
  } else if (kind == ModelKind::Dumay) {
    progress("dumay", 0.5);
    Fit d;
    d.data = build_chain_data(data_, init.views, frame1, 0, 0);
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
    final_fit = d;
  }

  FitResult res;
  progress("report", 0.8);
  finish(final_fit, kind, sid_main, &res);
  progress("done", 1.0);
  return res;
}

void FitContext::finish(const Fit& fit_in, ModelKind kind, double sid_main, FitResult* res) {
  Fit fit = fit_in;
  ChainProblem prob(&fit.data, fit.cfg, fit.state);
  const int ng = prob.global_dim(), nl = prob.local_dim();
  const int nviews = static_cast<int>(fit.data.views.size());

  // After the fit: the same identifiability check at the solution; a new undetermined
  // direction (rare: the init looked fine) is held and the model refitted.
  {
    std::vector<bool> m = fit.fixed;
    std::vector<HeldParam> extra;
    solve::SolveOptions so = solve_options(fit);
    hold_undetermined(prob, so, &m, &extra, design_words(fit.data));
    if (!extra.empty()) {
      for (const HeldParam& h : extra) note("held after the fit: " + h.name + " (" + h.why + ")");
      fit.held.insert(fit.held.end(), extra.begin(), extra.end());
      fit.fixed = m;
      stage_ = std::string(model_kind_name(kind)) + ".held";
      solve::solve(prob, solve_options(fit));
      fit.state = prob.state();
    }
  }
  for (const HeldParam& h : fit.held)
    note("held " + h.name + " at its starting value: " + h.why);

  std::vector<PerViewCamera> cams;
  std::vector<bool> pv_active;
  std::vector<solve::SolveSummary> pv_sums;
  cams = per_view_fits(fit, &pv_active, &pv_sums);

  // Residuals of the per-view cameras: the model for PerView, the gate's baseline for all.
  std::vector<Eigen::Vector2d> r_pv(fit.data.X.size(), Eigen::Vector2d::Zero());
  for (int j = 0; j < nviews; ++j) {
    const ChainView& v = fit.data.views[j];
    Mat34 P;
    Mat3 K;
    K << cams[j].f, 0, cams[j].u0, 0, cams[j].f, cams[j].v0, 0, 0, 1;
    P.leftCols<3>() = K * cams[j].R;
    P.col(3) = K * cams[j].t;
    for (int i = v.begin; i < v.end; ++i) {
      Eigen::Vector2d uv;
      if (!project(P, fit.data.X[i], &uv)) uv = Eigen::Vector2d(1e6, 1e6);
      r_pv[i] = uv - fit.data.uv[i];
    }
  }
  {
    double ss = 0;
    int cnt = 0;
    for (std::size_t i = 0; i < r_pv.size(); ++i)
      if (pv_active[i]) {
        ss += r_pv[i].squaredNorm();
        ++cnt;
      }
    res->per_view_rms_px = cnt ? std::sqrt(ss / cnt) : 0;
  }

  // Residual figures of the final model (the per-view cameras for PerView).
  std::vector<Eigen::Vector2d> r;
  std::vector<bool> active = fit.active;
  if (kind == ModelKind::PerView) {
    r = r_pv;
    active = pv_active;
    note("per-view: each view has its own E (6) and u0, v0; f is held at the M1 value " +
         fmt(fit.state.f, 2) + " px because a single planar view cannot separate f from "
         "the distance to the board");
  } else {
    r = residuals(prob);
  }
  double s2 = 0, sum = 0, mx = 0;
  int n = 0;
  for (int j = 0; j < nviews; ++j) {
    const ChainView& v = fit.data.views[j];
    ViewReport vr;
    vr.dataset_index = v.dataset_index;
    vr.alpha_deg = v.alpha_deg;
    vr.beta_deg = v.beta_deg;
    vr.sid_mm = v.sid_mm;
    double vs = 0;
    for (int i = v.begin; i < v.end; ++i) {
      ++vr.n_points;
      const double e = r[i].norm();
      if (!active[i]) {
        ++vr.n_rejected;
        res->rejected.push_back({v.dataset_index, fit.data.point_id[i], e});
        continue;
      }
      vs += e;
      vr.max_px = std::max(vr.max_px, e);
      s2 += e * e;
      sum += e;
      mx = std::max(mx, e);
      ++n;
    }
    const int used = vr.n_points - vr.n_rejected;
    vr.mean_px = used > 0 ? vs / used : 0;
    res->views.push_back(vr);
  }
  res->n_points = n;
  res->rms_px = n ? std::sqrt(s2 / n) : 0;
  res->mean_px = n ? sum / n : 0;
  res->max_px = mx;

  // Covariance and the parameter table.
  solve::SolveOptions so = solve_options(fit);
  const solve::Covariance cov = solve::covariance(prob, so);
  int n_free = 0;
  for (int i = 0; i < ng; ++i) n_free += fit.fixed.empty() || !fit.fixed[i];
  n_free += nl * nviews;
  res->n_params = kind == ModelKind::PerView ? 8 * nviews : n_free;
  if (!cov.ok) note("the covariance could not be computed (singular normal matrix)");
  const std::vector<std::string> names = prob.names();
  auto held_why = [&](int idx) -> const HeldParam* {
    for (const HeldParam& h : fit.held)
      if (h.index == idx) return &h;
    return nullptr;
  };
  auto sig = [&](int i) { return cov.ok ? std::sqrt(std::max(0.0, cov.global(i, i))) : 0.0; };
  auto push = [&](const std::string& name, double value, double sigma, int idx) {
    ParamReport p;
    p.name = name;
    p.value = value;
    p.sigma = sigma;
    if (idx >= 0)
      if (const HeldParam* h = held_why(idx)) {
        p.held = true;
        p.why = h->why;
        p.sigma = 0;
      }
    res->params.push_back(p);
  };
  if (kind != ModelKind::PerView) {
    const ChainState& s = prob.state();
    const Vec3 w0 = rotation_vector(s.kin.E0_R), wac = rotation_vector(s.kin.Eac);
    const char* ax = "xyz";
    for (int i = 0; i < 3; ++i) push(std::string("E0.rot.") + ax[i], w0(i), sig(i), i);
    for (int i = 0; i < 3; ++i) push(std::string("E0.t.") + ax[i], s.kin.E0_t(i), sig(3 + i), 3 + i);
    push("r", s.kin.r, sig(6), 6);
    const Eigen::Matrix<double, 3, 2> B = tangent_basis(s.kin.a);
    Eigen::Matrix3d ca = Eigen::Matrix3d::Zero();
    if (cov.ok) ca = B * cov.global.block<2, 2>(7, 7) * B.transpose();
    for (int i = 0; i < 3; ++i)
      push(std::string("a.") + ax[i], s.kin.a(i), std::sqrt(std::max(0.0, ca(i, i))),
           held_why(7) ? 7 : (held_why(8) ? 8 : -1));
    if (!fit.cfg.tie_p_to_r) {
      push("p.x", s.kin.p.x(), sig(9), 9);
      push("p.z", s.kin.p.z(), sig(10), 10);
    }
    for (int i = 0; i < 3; ++i) push(std::string("Eac.rot.") + ax[i], wac(i), sig(11 + i), 11 + i);
    for (int i = 14; i < ng; ++i) {
      double v = 0;
      if (names[i] == "f") v = s.f;
      else if (names[i] == "k") v = s.k;
      else if (names[i] == "delta") v = s.delta;
      else if (names[i][0] == 'u') v = s.cu[std::stoi(names[i].substr(3))];
      else v = s.cv[std::stoi(names[i].substr(3))];
      push(names[i], v, sig(i), i);
    }
    for (int j = 0; j < nviews && nl == 2; ++j) {
      const double su = cov.ok ? std::sqrt(std::max(0.0, cov.local[j](0, 0))) : 0;
      const double sv = cov.ok ? std::sqrt(std::max(0.0, cov.local[j](1, 1))) : 0;
      push("pp[" + std::to_string(j) + "].u0", s.pp[j].x(), su, -1);
      push("pp[" + std::to_string(j) + "].v0", s.pp[j].y(), sv, -1);
    }
  }

  // Axis check (32)-(33) from each view's own extrinsic.
  const Kinematics& kin = prob.state().kin;
  for (int j = 0; j < nviews; ++j) {
    const ChainView& v = fit.data.views[j];
    Mat4 Ti = Mat4::Identity();
    Ti.topLeftCorner<3, 3>() = cams[j].R.transpose();
    Ti.topRightCorner<3, 1>() = -cams[j].R.transpose() * cams[j].t;
    Mat4 E0 = Mat4::Identity(), Eac = Mat4::Identity();
    E0.topLeftCorner<3, 3>() = kin.E0_R;
    E0.topRightCorner<3, 1>() = kin.E0_t;
    Eac.topLeftCorner<3, 3>() = kin.Eac;
    const Mat4 Ea = E0.inverse() * Ti * Eac.inverse() * ebeta(kin.r, v.beta_deg).inverse();
    const Mat4 Eb = ealpha(kin, v.alpha_deg).inverse() * E0.inverse() * Ti * Eac.inverse();
    AxisCheckRow row;
    row.dataset_index = v.dataset_index;
    row.alpha_deg = v.alpha_deg;
    row.beta_deg = v.beta_deg;
    const Eigen::AngleAxisd aa(Mat3(Ea.topLeftCorner<3, 3>()));
    Vec3 axa = aa.axis();
    double anga = aa.angle() / kDeg;
    if (axa.dot(kin.a) < 0) {
      axa = -axa;
      anga = -anga;
    }
    row.alpha_angle_err_deg = std::fabs(anga - v.alpha_deg);
    if (std::fabs(v.alpha_deg) > 0.5)
      row.alpha_axis_err_deg = std::acos(std::min(1.0, axa.dot(kin.a))) / kDeg;
    const Eigen::AngleAxisd bb(Mat3(Eb.topLeftCorner<3, 3>()));
    Vec3 axb = bb.axis();
    double angb = bb.angle() / kDeg;
    if (axb.x() < 0) {
      axb = -axb;
      angb = -angb;
    }
    row.beta_angle_err_deg = std::fabs(angb - v.beta_deg);
    if (std::fabs(v.beta_deg) > 0.5)
      row.beta_axis_err_deg = std::acos(std::min(1.0, axb.x())) / kDeg;
    res->axis_check.push_back(row);
  }

  // Projection uncertainty at a grid inside and beyond the calibrated domain.
  double amin = 1e300, amax = -1e300, bmin = 1e300, bmax = -1e300, smin = 1e300, smax = -1e300;
  for (const ChainView& v : fit.data.views) {
    amin = std::min(amin, v.alpha_deg);
    amax = std::max(amax, v.alpha_deg);
    bmin = std::min(bmin, v.beta_deg);
    bmax = std::max(bmax, v.beta_deg);
    smin = std::min(smin, v.sid_mm);
    smax = std::max(smax, v.sid_mm);
  }
  std::vector<Ray> rays;
  for (int j = 0; j < nviews; ++j) rays.push_back(central_ray(camera_of(prob, fit.data.views[j], j)));
  const Vec3 centre = rays_centre(rays);
  const std::vector<Vec3> lattice = lattice_around(centre, 100.0, 5);
  if (kind != ModelKind::PerView && cov.ok) {
    const AnglePoly frame = poly_frame(
        [&] {
          std::vector<ViewKey> k;
          for (const ChainView& v : fit.data.views) k.push_back({v.alpha_deg, v.beta_deg, v.sid_mm});
          return k;
        }(),
        0);
    const double as[5] = {amin - 15, amin, 0.5 * (amin + amax), amax, amax + 15};
    const double bs[5] = {bmin - 15, bmin, 0.5 * (bmin + bmax), bmax, bmax + 15};
    for (double a : as)
      for (double b : bs) {
        const Dataset none;
        ChainData u;
        ChainView v;
        v.alpha_deg = a;
        v.beta_deg = b;
        v.sid_mm = sid_main;
        AnglePoly fu = frame, fv = frame;
        fu.degree = fit.cfg.deg_u;
        fv.degree = fit.cfg.deg_v;
        v.basis_u = fu.basis(a, b);
        v.basis_v = fv.basis(a, b);
        v.begin = 0;
        v.end = static_cast<int>(lattice.size());
        u.views.push_back(v);
        u.X = lattice;
        u.uv.assign(lattice.size(), Eigen::Vector2d::Zero());
        u.point_id.assign(lattice.size(), 0);
        ChainState st = prob.state();
        int near = 0;
        if (nl == 2) {
          double best = 1e300;
          for (int j = 0; j < nviews; ++j) {
            const double d = std::hypot(fit.data.views[j].alpha_deg - a, fit.data.views[j].beta_deg - b);
            if (d < best) {
              best = d;
              near = j;
            }
          }
          st.pp = {prob.state().pp[near]};
        }
        ChainProblem up(&u, fit.cfg, st);
        JacobianRows jr(ng, nl);
        up.evaluate(true, jr);
        UncertaintyRow row;
        row.alpha_deg = a;
        row.beta_deg = b;
        row.sid_mm = sid_main;
        row.inside_domain = a >= amin && a <= amax && b >= bmin && b <= bmax;
        double ss = 0;
        int cnt = 0;
        for (std::size_t i = 0; i < jr.G.size(); ++i) {
          Eigen::Matrix2d S = jr.G[i] * cov.global * jr.G[i].transpose();
          if (nl == 2) {
            const Eigen::Matrix2d X = jr.G[i] * cov.cross[near] * jr.L[i].transpose();
            S += X + X.transpose() + jr.L[i] * cov.local[near] * jr.L[i].transpose();
          }
          const double s1 = std::sqrt(std::max(0.0, S.trace()));
          ss += s1 * s1;
          row.max_px = std::max(row.max_px, s1);
          ++cnt;
        }
        row.rms_px = cnt ? std::sqrt(ss / cnt) : 0;
        res->uncertainty.push_back(row);
      }
    if (nl == 2)
      note("projection uncertainty of m1 away from the calibrated views uses the nearest "
           "view's principal point (as the runtime does)");
  }

  // The Model for the blob.
  Model& m = res->model;
  m.kind = kind;
  m.flags = 0;
  if (data_.width > 0) m.image_width = static_cast<std::uint32_t>(data_.width);
  if (data_.height > 0) m.image_height = static_cast<std::uint32_t>(data_.height);
  const ChainState& s = prob.state();
  m.kin = s.kin;
  m.domain.alpha_min_deg = amin;
  m.domain.alpha_max_deg = amax;
  m.domain.beta_min_deg = bmin;
  m.domain.beta_max_deg = bmax;
  m.domain.sid_min_mm = smin;
  m.domain.sid_max_mm = smax;
  m.domain.angle_tol_deg = 0.5;
  m.domain.sid_tol_mm = 0.5;
  for (const ChainView& v : fit.data.views) m.domain.views.push_back({v.alpha_deg, v.beta_deg, v.sid_mm});
  AnglePoly frame = poly_frame(m.domain.views, 0);
  m.u0_poly = frame;
  m.v0_poly = frame;
  if (fit.cfg.focal == FocalKind::Fixed) {
    m.focal_kind = FocalKind::Fixed;
    m.f_px = s.f;
    m.sid_cal_mm = sid_main;
    m.pixel_pitch_mm = data_.pixel_spacing_mm > 0 ? data_.pixel_spacing_mm : sid_main / s.f;
    if (!(data_.pixel_spacing_mm > 0))
      note("the dataset gives no pixel spacing: pixel_pitch_mm set to sid / f = " +
           fmt(m.pixel_pitch_mm, 5) + " mm");
  } else {
    m.focal_kind = FocalKind::LinearSid;
    m.k_px_per_mm = s.k;
    m.delta_mm = s.delta;
    m.pixel_pitch_mm = 1.0 / s.k;
    // Plate views count in the SID domain of M3: their SIDs fixed the focal law.
    for (const DatasetView& v : data_.views)
      if (v.setup == Setup::PlateOnDetector) {
        m.domain.sid_min_mm = std::min(m.domain.sid_min_mm, v.sid_mm);
        m.domain.sid_max_mm = std::max(m.domain.sid_max_mm, v.sid_mm);
      }
  }
  if (!fit.cfg.pp_per_view) {
    m.u0_poly.degree = fit.cfg.deg_u;
    m.u0_poly.coef = s.cu;
    m.v0_poly.degree = fit.cfg.deg_v;
    m.v0_poly.coef = s.cv;
  } else {
    Eigen::Vector2d mean = Eigen::Vector2d::Zero();
    for (const auto& pp : s.pp) mean += pp;
    mean /= std::max(1, nviews);
    m.u0_poly.coef = {mean.x()};
    m.v0_poly.coef = {mean.y()};
  }
  if (kind == ModelKind::M1) m.view_pp = s.pp;
  if (kind == ModelKind::PerView) {
    m.view_cams = cams;
    m.focal_kind = FocalKind::Fixed;
  }
  m.meta.created_unix_s = static_cast<std::int64_t>(std::time(nullptr));
  m.meta.rms_px = res->rms_px;
  m.meta.mean_px = res->mean_px;
  m.meta.max_px = res->max_px;
  m.meta.n_points = static_cast<std::uint32_t>(res->n_points);
  m.meta.n_rejected = static_cast<std::uint32_t>(res->rejected.size());
  m.meta.seed = opt_.seed;
  m.meta.device = data_.device;
  m.meta.phantom = data_.phantom_name;
  m.meta.fitter_version = "carm-fit 0.1.0";

  // Never hand back a model that explains a minority of the data, or a negative radius:
  // both mean the data and the model kind disagree, not that the points are outliers.
  const std::size_t n_all = res->rejected.size() + static_cast<std::size_t>(res->n_points);
  if (2 * res->rejected.size() > n_all)
    throw FitError("model " + std::string(model_kind_name(kind)) + " rejected " +
                   std::to_string(res->rejected.size()) + " of " + std::to_string(n_all) +
                   " points: the data does not follow this model (check that the angles are "
                   "continuous, e.g. not wrapped at +-180 deg, and that the SIDs are right)");
  if (kind != ModelKind::PerView && !(m.kin.r > 0))
    throw FitError("the fitted source-circle radius r = " + fmt(m.kin.r, 1) +
                   " mm is not positive: the beta range (" + fmt(m.domain.beta_min_deg, 2) +
                   " .. " + fmt(m.domain.beta_max_deg, 2) +
                   " deg) is too narrow to place the beta axis; acquire views over a wider "
                   "beta range, or set beta constant so that r is held");
  if (!res->rejected.empty())
    note(std::to_string(res->rejected.size()) + " points rejected beyond " +
         fmt(opt_.reject_sigmas, 1) + " robust sigmas (1.4826 MAD)");
  quality_gate(kind, res);
  res->log = log_;
  res->cv = cv_rows_;
  res->notes = notes_;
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
    why = "model " + std::string(model_kind_name(kind)) + " leaves " + fmt(rms, 2) +
          " px rms where per-view cameras (own pose and principal point, f " +
          "held) leave " + fmt(pv, 2) + " px on the same points: an excess of " +
          fmt(excess, 2) + " px, above the limit max(" + fmt(kGateExcessFloorPx, 1) + " px, " +
          fmt(kGateExcessRatio, 1) + " x per-view) = " + fmt(limit, 2) + " px";
  else if (noise)
    why = "even per-view cameras (own pose and principal point) leave " + fmt(pv, 2) +
          " px rms, above the " + fmt(kGateNoisePx, 1) + " px a pinhole camera leaves on "
          "detected points";
  if (why.empty()) {
    note(std::string(kind == ModelKind::Dumay ? "quality gate (noise test only for the ideal "
                                                "dumay model) passed"
                                              : "quality gate passed") + ": rms " + fmt(rms, 3) + " px, per-view cameras " + fmt(pv, 3) +
         " px, excess " + fmt(excess, 3) + " px (limit " + fmt(limit, 2) + " px)");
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
