#include "init/initialize.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <nlopt.hpp>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <sstream>

#include "init/input_checks.hpp"
#include "init/readout_checks.hpp"
#include "init/zhang.hpp"
#include "util/decimals.hpp"

namespace carm::fit {

namespace {

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

Mat3 rot_x(double rad) {
  return Eigen::AngleAxisd(rad, Vec3::UnitX()).toRotationMatrix();
}

struct UsedView {
  int index = 0;
  double alpha_deg = 0, beta_deg = 0;
  Mat4 T = Mat4::Identity();  // T_w_cam from Zhang
};

struct Zhang {
  double f = 0, u0 = 0, v0 = 0, rms = 0;
  int iterations = 0, rejected = 0;
  std::vector<Mat3> R;
  std::vector<Vec3> t;
};

// Zhang's method with constant intrinsics through OpenCV: square pixels (fixed aspect 1),
// no skew (OpenCV has none), no distortion. Slow (about 4 s for 56 views of 680 points:
// OpenCV solves the dense normal equations of all views); kept as the cross-check.
Zhang run_zhang_opencv(const Dataset& data, const std::vector<int>& used, double f_guess,
                       bool planar, const InitOptions& opt) {
  std::vector<std::vector<cv::Point3f>> obj(used.size());
  std::vector<std::vector<cv::Point2f>> img(used.size());
  for (std::size_t j = 0; j < used.size(); ++j) {
    for (const ImagePoint& p : data.views[used[j]].points) {
      const Vec3& X = data.phantom.at(p.id);
      obj[j].emplace_back(float(X.x()), float(X.y()), float(X.z()));
      img[j].emplace_back(float(p.u), float(p.v));
    }
  }
  int flags = cv::CALIB_FIX_ASPECT_RATIO | cv::CALIB_ZERO_TANGENT_DIST | cv::CALIB_FIX_K1 |
              cv::CALIB_FIX_K2 | cv::CALIB_FIX_K3 | cv::CALIB_FIX_K4 | cv::CALIB_FIX_K5 |
              cv::CALIB_FIX_K6;
  cv::Mat K = cv::Mat::eye(3, 3, CV_64F);  // fx/fy = 1 is the ratio CALIB_FIX_ASPECT_RATIO keeps
  if (!planar) {
    // OpenCV's closed-form start needs Z = 0; otherwise it must be given a guess.
    K.at<double>(0, 0) = K.at<double>(1, 1) = f_guess;
    K.at<double>(0, 2) = 0.5 * (data.width - 1.0);
    K.at<double>(1, 2) = 0.5 * (data.height - 1.0);
    flags |= cv::CALIB_USE_INTRINSIC_GUESS;
  }
  cv::Mat dist = cv::Mat::zeros(5, 1, CV_64F);
  std::vector<cv::Mat> rvecs, tvecs;
  const cv::TermCriteria crit(cv::TermCriteria::COUNT | cv::TermCriteria::EPS,
                              opt.zhang_max_iterations, opt.zhang_eps);
  Zhang z;
  try {
    z.rms = cv::calibrateCamera(obj, img, cv::Size(data.width, data.height), K, dist, rvecs, tvecs,
                                flags, crit);
  } catch (const cv::Exception& e) {
    throw InitError(std::string("initialize: Zhang's calibration (cv::calibrateCamera) failed: ") +
                    e.what());
  }
  z.f = K.at<double>(0, 0);
  z.u0 = K.at<double>(0, 2);
  z.v0 = K.at<double>(1, 2);
  for (std::size_t j = 0; j < used.size(); ++j) {
    cv::Mat Rcv;
    cv::Rodrigues(rvecs[j], Rcv);
    Mat3 R;
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) R(r, c) = Rcv.at<double>(r, c);
    z.R.push_back(R);
    z.t.emplace_back(tvecs[j].at<double>(0), tvecs[j].at<double>(1), tvecs[j].at<double>(2));
  }
  return z;
}

// The same model, solved by fitter/init/zhang.cpp (block-sparse LM, about 100x faster).
Zhang run_zhang_fast(const Dataset& data, const std::vector<int>& used, double f_guess, bool planar,
                     const InitOptions& opt) {
  detail::ZhangViews zv;
  zv.width = data.width;
  zv.height = data.height;
  for (int j : used) {
    zv.X.emplace_back();
    zv.x.emplace_back();
    for (const ImagePoint& p : data.views[j].points) {
      zv.X.back().push_back(data.phantom.at(p.id));
      zv.x.back().emplace_back(p.u, p.v);
    }
  }
  detail::ZhangOptions zo;
  zo.planar_z0 = planar;
  zo.f_guess_px = f_guess;
  zo.max_iterations = opt.zhang_max_iterations;
  zo.rel_tol = opt.zhang_eps;
  zo.reject_sigmas = opt.zhang_reject_sigmas;
  detail::ZhangResult r;
  try {
    r = detail::zhang_constant_intrinsics(zv, zo);
  } catch (const std::runtime_error& e) {
    throw InitError(std::string("initialize: Zhang's method failed: ") + e.what());
  }
  return {r.f, r.u0, r.v0, r.rms_px, r.iterations, r.rejected, r.R, r.t};
}

// One equation (12) of a pair of views sharing alpha: E12 = T_i^-1 T_j.
struct BetaPair {
  double d = 0;  // beta_j - beta_i, rad
  Vec3 w;        // rotation vector of E12
  Vec3 t;        // translation of E12, mm
};

// (12) modelled: Eac^-1 Ebeta(d) Eac = rotation vector d Rac^T x, translation Rac^T r g(d).
Vec3 model_w(const Mat3& Rac, double d) {
  return d * Rac.transpose().col(0);
}
Vec3 model_t(const Mat3& Rac, double r, double d) {
  return Rac.transpose() * Vec3(0, r * std::sin(d), r - r * std::cos(d));
}

// Cost (15), rotation errors scaled by r so that both terms are in mm.
double pair_cost(const std::vector<BetaPair>& pairs, const Mat3& Rac, double r, double w_scale) {
  double s = 0;
  for (const BetaPair& p : pairs)
    s += w_scale * w_scale * (p.w - model_w(Rac, p.d)).squaredNorm() +
         (p.t - model_t(Rac, r, p.d)).squaredNorm();
  return s;
}

struct RefineCtx {
  const std::vector<BetaPair>* pairs;
  Mat3 Rac0;
  double r0, w_scale;
};

double refine_objective(unsigned n, const double* x, double* grad, void* data) {
  (void)n;
  (void)grad;  // derivative-free
  const RefineCtx& c = *static_cast<const RefineCtx*>(data);
  const Mat3 Rac = exp_so3(Vec3(x[0], x[1], x[2])) * c.Rac0;
  return pair_cost(*c.pairs, Rac, c.r0 + x[3], c.w_scale);
}

// r and Eac from the pairs: closed form, then (15) refined with NLopt (BOBYQA).
void estimate_r_eac(const std::vector<BetaPair>& pairs, double* r_out, Mat3* Rac_out,
                    std::vector<std::string>* notes) {
  // The rotation axis of every E12 is Rac^T x (cam coordinates) with angle d:
  // least squares of w = d n gives n ~ sum d w.
  Vec3 sum = Vec3::Zero();
  for (const BetaPair& p : pairs) sum += p.d * p.w;
  const Vec3 n = sum.normalized();
  // (13) in least squares over the pairs: |t12| = r 2 sin(|d| / 2).
  double num = 0, den = 0;
  for (const BetaPair& p : pairs) {
    const double s = 2 * std::sin(0.5 * std::fabs(p.d));
    num += p.t.norm() * s;
    den += s * s;
  }
  const double r = num / den;
  // The rotations leave a roll about x free: Rac = Rx(phi) R0 with R0 n = x. The
  // translations fix phi: Rac t12 = r (0, sin d, 1 - cos d), a 2-D Procrustes in y-z.
  const Mat3 R0 = Eigen::Quaterniond::FromTwoVectors(n, Vec3::UnitX()).toRotationMatrix();
  double s_re = 0, s_im = 0;  // S = sum Q conj(G), Q = q_y + i q_z, G = g_y + i g_z
  for (const BetaPair& p : pairs) {
    const Vec3 q = R0 * p.t;
    const double gy = r * std::sin(p.d), gz = r - r * std::cos(p.d);
    s_re += q.y() * gy + q.z() * gz;
    s_im += q.z() * gy - q.y() * gz;
  }
  const double phi = -std::atan2(s_im, s_re);  // e^{i phi} = conj(S) / |S|
  const Mat3 Rac0 = rot_x(phi) * R0;

  RefineCtx ctx{&pairs, Rac0, r, r};
  nlopt::opt solver(nlopt::LN_BOBYQA, 4);
  solver.set_min_objective(refine_objective, &ctx);
  solver.set_xtol_abs(std::vector<double>{1e-9, 1e-9, 1e-9, 1e-6});
  solver.set_ftol_rel(1e-14);
  solver.set_maxeval(2000);
  solver.set_initial_step(std::vector<double>{0.01, 0.01, 0.01, 1.0});
  std::vector<double> x(4, 0.0);
  double cost = 0;
  try {
    solver.optimize(x, cost);
  } catch (const std::exception& e) {
    notes->push_back(std::string("r/Eac refinement (15) stopped early (") + e.what() +
                     "); the closed-form values are used");
    x.assign(4, 0.0);
  }
  const double cost0 = pair_cost(pairs, Rac0, r, r);
  if (!(cost <= cost0)) x.assign(4, 0.0);
  *Rac_out = exp_so3(Vec3(x[0], x[1], x[2])) * Rac0;
  *r_out = r + x[3];
}

}  // namespace

InitResult initialize(const Dataset& data, double sid_mm, const InitOptions& opt) {
  const auto t_start = Clock::now();
  InitResult res;
  const double tol = opt.tolerances.same_angle_deg;

  // Which views: motion views at this SID with enough labelled points.
  std::vector<int> used;
  std::string skipped;  // the degenerate views, for the error when too few remain
  double sid_min = 1e300, sid_max = -1e300;
  for (std::size_t j = 0; j < data.views.size(); ++j) {
    const DatasetView& v = data.views[j];
    if (v.setup != Setup::Motion) continue;
    if (sid_mm > 0 && std::fabs(v.sid_mm - sid_mm) > opt.tolerances.same_sid_mm) continue;
    for (const ImagePoint& p : v.points)
      if (!data.phantom.count(p.id))
        throw InitError("initialize: view " + std::to_string(j) + " names control point " +
                        std::to_string(p.id) + ", which the phantom does not define");
    if (v.points.size() < static_cast<std::size_t>(opt.tolerances.min_points_per_view)) {
      res.notes.push_back("view " + std::to_string(j) + " skipped: " +
                          std::to_string(v.points.size()) + " points, fewer than " +
                          std::to_string(opt.tolerances.min_points_per_view));
      continue;
    }
    const std::string why = degenerate_view_reason(data, int(j));
    if (!why.empty()) {
      res.notes.push_back(describe_view_in_file(data, int(j)) + " skipped as degenerate: " + why);
      res.skipped_degenerate.push_back(int(j));
      skipped += (skipped.empty() ? "; skipped as degenerate: " : "; ") +
                 describe_view(data, int(j)) + ": " + why;
      continue;
    }
    sid_min = std::min(sid_min, v.sid_mm);
    sid_max = std::max(sid_max, v.sid_mm);
    used.push_back(int(j));
  }
  if (used.size() < 3)
    throw InitError("initialize: " + std::to_string(used.size()) + " usable motion views " +
                    (sid_mm > 0 ? "at SID " + decimals(sid_mm, 1) + " mm" : "(any SID)") +
                    "; Zhang's method needs at least 3 views with " +
                    std::to_string(opt.tolerances.min_points_per_view) +
                    " or more points each" + skipped);
  // One SID: every view within same_sid_mm of the middle of their range.
  if (sid_max - sid_min > 2.0 * opt.tolerances.same_sid_mm)
    throw InitError("initialize: the motion views span SIDs " +
                    decimals(sid_min, 1) + " to " + decimals(sid_max, 1) + " mm" +
                    "; constant intrinsics need one SID: pass sid_mm");
  if (data.width <= 0 || data.height <= 0)
    throw InitError("initialize: the dataset gives no image size (width, height)");
  const double sid = 0.5 * (sid_min + sid_max);

  bool planar = true;
  for (int j : used)
    for (const ImagePoint& p : data.views[j].points)
      if (std::fabs(data.phantom.at(p.id).z()) > 1e-6) planar = false;
  if (!planar) {
    if (!(data.pixel_spacing_mm > 0))
      throw InitError(
          "initialize: the phantom is not a board in Z = 0, so Zhang's closed-form start does "
          "not apply and the solve must start from f = SID / pixel spacing: set the dataset's "
          "pixel spacing");
    res.notes.push_back("phantom not in Z = 0: Zhang started from f = SID / pixel spacing = " +
                        decimals(sid / data.pixel_spacing_mm, 1) + " px");
  }

  // A mirrored read-out first: a 3-D phantom's Zhang start would fail on it obscurely (a
  // planar board cannot tell; the note says so).
  if (opt.physics_checks)
    res.notes.push_back(check_readout_orientation(data, used, opt.physics_as_notes, &res.notes));

  // 1. Zhang's method, constant intrinsics.
  const auto t_zhang = Clock::now();
  const double f_guess = data.pixel_spacing_mm > 0 ? sid / data.pixel_spacing_mm : 0.0;
  const Zhang z = opt.zhang_opencv ? run_zhang_opencv(data, used, f_guess, planar, opt)
                                   : run_zhang_fast(data, used, f_guess, planar, opt);
  res.seconds_zhang = seconds_since(t_zhang);
  if (!(z.f > 0) || !std::isfinite(z.f))
    throw InitError("initialize: Zhang's method gave a focal length of " + significant(z.f, 6) +
                    " px; the views may all face the board head-on (tilt them)");
  res.f_px = z.f;
  res.zhang_rms_px = z.rms;
  res.zhang_iterations = z.iterations;
  res.zhang_rejected = z.rejected;
  if (z.rejected > 0)
    res.notes.push_back("Zhang's method dropped " + std::to_string(z.rejected) +
                        " points as gross outliers");
  res.views = used;
  res.view_R = z.R;
  res.view_t = z.t;
  res.pp.assign(used.size(), Eigen::Vector2d(z.u0, z.v0));
  if (z.rms > 5.0)
    res.notes.push_back("Zhang's RMS is " + decimals(z.rms, 2) +
                        " px: check the point labels and the lens distortion correction");

  if (opt.physics_checks) {
    // Before (12)-(21): wrong units or axes would surface there as a misleading failure.
    const PoseSet ps{used, z.R, z.t, z.f};
    // Same read-out first (its finding is the more specific), its figures last.
    const std::string same =
        check_same_readout_views(data, used, z.f, opt.physics_as_notes, &res.notes, opt.tolerances);
    std::string figures;
    for (const std::string& f :
         {check_angles_against_poses(data, ps, opt.physics_as_notes, &res.notes, opt.tolerances),
          check_magnification(data, ps, opt.physics_as_notes, &res.notes),
          check_focal_against_sid(data, ps, {}, opt.physics_as_notes, &res.notes)})
      if (!f.empty()) figures += (figures.empty() ? "" : "; ") + f;
    res.notes.push_back("physics checks: " + figures + "; " + same);
  }

  std::vector<UsedView> vs;
  for (std::size_t j = 0; j < used.size(); ++j) {
    const DatasetView& v = data.views[used[j]];
    const Mat4 E = rigid(z.R[j], z.t[j]);
    vs.push_back({used[j], v.alpha_deg, v.beta_deg, rigid_inverse(E)});
  }

  // Group by alpha: views within tol of each other share an alpha.
  std::vector<std::size_t> order(vs.size());
  for (std::size_t j = 0; j < order.size(); ++j) order[j] = j;
  std::sort(order.begin(), order.end(),
            [&](std::size_t a, std::size_t b) { return vs[a].alpha_deg < vs[b].alpha_deg; });
  std::vector<std::vector<std::size_t>> groups;
  for (std::size_t k = 0; k < order.size(); ++k) {
    if (k == 0 || vs[order[k]].alpha_deg - vs[order[k - 1]].alpha_deg > tol) groups.emplace_back();
    groups.back().push_back(order[k]);
  }
  auto group_alpha = [&](const std::vector<std::size_t>& g) {
    double s = 0;
    for (std::size_t j : g) s += vs[j].alpha_deg;
    return s / double(g.size());
  };

  // 2. r and Eac from the pairs of views sharing alpha with distinct betas (12)-(15).
  std::vector<BetaPair> pairs;
  for (const auto& g : groups)
    for (std::size_t x = 0; x < g.size(); ++x)
      for (std::size_t y = x + 1; y < g.size(); ++y) {
        const UsedView &vi = vs[g[x]], &vj = vs[g[y]];
        const double d = (vj.beta_deg - vi.beta_deg) * kDegToRad;
        if (std::fabs(d) < opt.tolerances.min_axis_step_deg * kDegToRad) continue;
        const Mat4 E12 = rigid_inverse(vi.T) * vj.T;
        pairs.push_back({d, log_so3(E12.topLeftCorner<3, 3>()), E12.topRightCorner<3, 1>()});
      }
  Kinematics& kin = res.kin;
  if (pairs.empty()) {
    res.r_held = true;
    // A real C-arm's beta axis passes near the isocentre, where the central rays meet: hold
    // r at the source's distance to it, so that a secondary that drifts by a fraction of a
    // degree (a console's rounding, CONRAD's derived angles) turns the camera about the right
    // point. 0.75 SID when the rays do not meet in front of the sources (one view).
    std::vector<Ray> rays;
    for (std::size_t j = 0; j < used.size(); ++j)
      rays.push_back({-z.R[j].transpose() * z.t[j], z.R[j].transpose().col(2)});
    const Vec3 iso = rays_centre(rays);
    double dist = 0;
    for (const Ray& r : rays) dist += (iso - r.origin).dot(r.direction) / double(rays.size());
    const bool meet = rays.size() >= 2 && dist > 0.2 * sid && dist < sid;
    kin.r = opt.r_hold_mm > 0 ? opt.r_hold_mm : meet ? dist : 0.75 * sid;
    kin.Eac = Mat3::Identity();
    res.notes.push_back(
        "beta never changes between views of one alpha: r and Eac cannot be estimated (the "
        "split of the fixed rotation between E0 and Eac is free); held r = " +
        decimals(kin.r, 1) + " mm" +
        (opt.r_hold_mm > 0 ? std::string(" (given)")
                           : meet ? std::string(" (the sources' distance to where the central rays meet)")
                                  : std::string(" (0.75 SID)")) +
        " and Eac = identity; the fit must hold them too");
  } else {
    estimate_r_eac(pairs, &kin.r, &kin.Eac, &res.notes);
    if (!(kin.r > 0) || !std::isfinite(kin.r))
      throw InitError("initialize: the beta pairs give a source-circle radius of " +
                      significant(kin.r, 6) + " mm; check the sign and units of the beta angles");
  }
  const Mat4 Eac4 = rigid(kin.Eac, Vec3::Zero());

  // E0 (or, with no alpha = 0 view, F = E0 Ealpha(g)) averaged over the base group.
  std::size_t base = 0;
  for (std::size_t g = 1; g < groups.size(); ++g)
    if (std::fabs(group_alpha(groups[g])) < std::fabs(group_alpha(groups[base]))) base = g;
  const double g_alpha = group_alpha(groups[base]);
  const bool base_is_zero = std::fabs(g_alpha) <= tol;
  Mat3 Rsum = Mat3::Zero();
  Vec3 tsum = Vec3::Zero();
  for (std::size_t j : groups[base]) {
    const Mat4 F = vs[j].T * rigid_inverse(ebeta(kin.r, vs[j].beta_deg) * Eac4);
    Rsum += F.topLeftCorner<3, 3>();
    tsum += F.topRightCorner<3, 1>();
  }
  const Mat4 F = rigid(nearest_rotation(Rsum), tsum / double(groups[base].size()));
  const double g_used = base_is_zero ? 0.0 : g_alpha;
  if (!base_is_zero)
    res.notes.push_back("no alpha = 0 view: E0 taken from the " + decimals(g_alpha, 2) + " deg" +
                        " views with the alpha rotation removed");

  // 3. The alpha axis from the views outside the base group (16)-(21).
  std::vector<double> dal;
  std::vector<Mat3> Ra;
  std::vector<Vec3> ta;
  Vec3 asum = Vec3::Zero();
  const Mat4 Finv = rigid_inverse(F);
  for (std::size_t g = 0; g < groups.size(); ++g) {
    if (g == base) continue;
    for (std::size_t j : groups[g]) {
      const Mat4 A = Finv * vs[j].T * rigid_inverse(ebeta(kin.r, vs[j].beta_deg) * Eac4);
      const double d = (vs[j].alpha_deg - g_used) * kDegToRad;
      dal.push_back(d);
      Ra.push_back(A.topLeftCorner<3, 3>());
      ta.push_back(A.topRightCorner<3, 1>());
      // Least squares of w = d a: the sign of a follows the console's alpha (physics).
      asum += d * log_so3(Ra.back());
    }
  }
  if (Ra.empty() || asum.norm() < 1e-12) {
    res.axis_held = true;
    kin.a = Vec3::UnitY();
    kin.p = Vec3(0, 0, kin.r);
    res.notes.push_back(
        "alpha never changes: the alpha axis cannot be estimated; held "
        "a = (0, 1, 0), p = (0, 0, r); the fit must hold them too");
  } else {
    kin.a = asum.normalized();
    // (18) with p = (px, 0, pz) (20), least squares over all views (21).
    Eigen::MatrixXd M(3 * Ra.size(), 2);
    Eigen::VectorXd b(3 * Ra.size());
    double worst = 0;
    for (std::size_t j = 0; j < Ra.size(); ++j) {
      const Mat3 IR = Mat3::Identity() - Ra[j];
      M.block<3, 1>(3 * j, 0) = IR.col(0);
      M.block<3, 1>(3 * j, 1) = IR.col(2);
      b.segment<3>(3 * j) = ta[j];
      worst = std::max(worst, std::fabs(log_so3(Ra[j]).norm() - std::fabs(dal[j])));
    }
    const Eigen::Vector2d pxz = M.colPivHouseholderQr().solve(b);
    kin.p = Vec3(pxz(0), 0, pxz(1));
    if (std::fabs(kin.a.y()) < 0.3)
      res.notes.push_back("the alpha axis is far from the ref y axis (a_y = " +
                          decimals(kin.a.y(), 2) + "): p on the x-z plane is poorly conditioned");
    if (worst > 2.0 * kDegToRad)
      res.notes.push_back("the alpha rotation of some view differs from its console angle by " +
                          decimals(worst * kRadToDeg, 2) + " deg: check the angle read-outs");
  }
  // E0 = F Ealpha(g)^-1 (F itself when the base group is alpha = 0).
  const Mat4 E0 = base_is_zero ? F : F * rigid_inverse(ealpha(kin, g_alpha));
  kin.E0_R = E0.topLeftCorner<3, 3>();
  kin.E0_t = E0.topRightCorner<3, 1>();

  res.seconds_total = seconds_since(t_start);
  if (opt.verbose) {
    std::fprintf(stderr,
                 "initialize: %zu views, %zu beta pairs, Zhang %.3f s (rms %.3f px, f %.2f px), "
                 "total %.3f s\n",
                 used.size(), pairs.size(), res.seconds_zhang, z.rms, z.f, res.seconds_total);
    for (const std::string& n : res.notes)
      std::fprintf(stderr, "initialize: note: %s\n", n.c_str());
  }
  return res;
}

}  // namespace carm::fit
