#include "init/input_checks.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <cstdio>

#include "util/decimals.hpp"

namespace carm::fit {

namespace {

constexpr double kMaxPhantomMm = 1e5;  // 100 m: beyond any phantom, before overflow

std::string num_g(double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.3g", v);
  return buf;
}

// Singular values (descending) of the centred points, divided by sqrt(n): the standard
// deviations along the principal axes.
template <int D>
Eigen::Matrix<double, D, 1> spreads(const std::vector<Eigen::Matrix<double, D, 1>>& pts) {
  Eigen::Matrix<double, D, 1> c = Eigen::Matrix<double, D, 1>::Zero();
  for (const auto& p : pts) c += p;
  c /= double(pts.size());
  Eigen::Matrix<double, D, D> S = Eigen::Matrix<double, D, D>::Zero();
  for (const auto& p : pts) S += (p - c) * (p - c).transpose();
  S /= double(pts.size());
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, D, D>> es(S);
  Eigen::Matrix<double, D, 1> out;
  for (int i = 0; i < D; ++i) out(i) = std::sqrt(std::max(0.0, es.eigenvalues()(D - 1 - i)));
  return out;
}

double rot_angle_deg(const Mat3& R) {
  return std::acos(std::clamp(0.5 * (R.trace() - 1.0), -1.0, 1.0)) / kDegToRad;
}

Mat3 rot(const Vec3& axis, double deg) {
  return Eigen::AngleAxisd(deg * kDegToRad, axis).toRotationMatrix();
}

// How the recorded (alpha, beta) are read under one hypothesis.
struct Reading {
  bool swap;
  double scale;
};

struct Mismatch {
  double rms_deg = 1e300;
  int worst_i = -1, worst_j = -1;
  double worst_rec_deg = 0, worst_img_deg = 0, worst_err_deg = 0;
};

// Relative rotations of the views (images, Zhang) against those the ideal chain gives for
// the angles read as `rd`: C_i^T C_j = Rac^T Rb(-b_i) Ra(a_j - a_i) Rb(b_j) Rac for camera ->
// world rotations C = R0 Ra Rb Rac (MODEL.md (4)-(8)); R0 cancels, Rac (unknown) is fitted by
// aligning rotation vectors. Both senses of the alpha axis are tried (a flip of beta's
// sense is the same up to a rotation that Rac absorbs).
Mismatch mismatch(const Dataset& data, const PoseSet& ps, const std::vector<std::pair<int, int>>& pairs,
                  const Reading& rd) {
  Mismatch best;
  for (double sense : {1.0, -1.0}) {
    auto P = [&](int i, int j) {
      const DatasetView &vi = data.views[ps.views[i]], &vj = data.views[ps.views[j]];
      double ai = vi.alpha_deg, bi = vi.beta_deg, aj = vj.alpha_deg, bj = vj.beta_deg;
      if (rd.swap) {
        std::swap(ai, bi);
        std::swap(aj, bj);
      }
      return Mat3(rot(Vec3::UnitX(), -bi * rd.scale) * rot(sense * Vec3::UnitY(), (aj - ai) * rd.scale) *
                  rot(Vec3::UnitX(), bj * rd.scale));
    };
    auto M = [&](int i, int j) { return Mat3(ps.R[i] * ps.R[j].transpose()); };
    // Kabsch: log M = Q log P with Q = Rac^T, over the pairs whose angles are well defined.
    Mat3 H = Mat3::Zero();
    for (const auto& [i, j] : pairs) {
      const Mat3 p = P(i, j), m = M(i, j);
      const double ap = rot_angle_deg(p), am = rot_angle_deg(m);
      if (ap < 1 || ap > 150 || am < 1 || am > 150) continue;
      H += log_so3(p) * log_so3(m).transpose();
    }
    const Mat3 Q = H.norm() > 0 ? nearest_rotation(H.transpose()) : Mat3(Mat3::Identity());
    Mismatch m;
    double ss = 0, worst = -1;
    for (const auto& [i, j] : pairs) {
      const Mat3 p = Q * P(i, j) * Q.transpose(), mm = M(i, j);
      const double e = rot_angle_deg(mm.transpose() * p);
      ss += e * e;
      if (e > worst) {
        worst = e;
        m.worst_i = i;
        m.worst_j = j;
        m.worst_rec_deg = rot_angle_deg(p);
        m.worst_img_deg = rot_angle_deg(mm);
        m.worst_err_deg = e;
      }
    }
    m.rms_deg = std::sqrt(ss / double(std::max<std::size_t>(1, pairs.size())));
    if (m.rms_deg < best.rms_deg) best = m;
  }
  return best;
}

}  // namespace

void refuse_or_note(const std::string& msg, bool as_notes, std::vector<std::string>* notes) {
  if (!as_notes) throw ImplausibleInputError(msg);
  notes->push_back("accepted by --accept-poor-fit: " + msg);
}

std::string describe_view(const Dataset& data, int view) {
  const DatasetView& v = data.views[view];
  std::string s = "views[" + std::to_string(view) + "] (alpha " + decimals(v.alpha_deg, 2) +
                  " deg, beta " + decimals(v.beta_deg, 2) + " deg, SID " + decimals(v.sid_mm, 1) +
                  " mm";
  if (!v.image.empty()) s += ", image " + v.image;
  return s + ")";
}

std::string describe_view_in_file(const Dataset& data, int view) {
  return (data.path.empty() ? "" : data.path + ": ") + describe_view(data, view);
}

std::string degenerate_phantom_reason(const Dataset& data) {
  if (data.phantom.size() < 4)
    return "the phantom has " + std::to_string(data.phantom.size()) +
           " control points; a pose needs at least 4 that are not on one line";
  std::vector<Vec3> pts;
  for (const auto& [id, X] : data.phantom) {
    if (!X.allFinite() || X.cwiseAbs().maxCoeff() > kMaxPhantomMm)
      return "phantom point " + std::to_string(id) + " is at (" + num_g(X.x()) + ", " +
             num_g(X.y()) + ", " + num_g(X.z()) + ") mm, beyond any phantom (|X| <= " +
             num_g(kMaxPhantomMm) + " mm); check the phantom's coordinates and units";
    pts.push_back(X);
  }
  const Vec3 s = spreads<3>(pts);
  if (!(s(0) > 1e-9))
    return "all " + std::to_string(pts.size()) +
           " phantom points coincide: the phantom is degenerate (give each control point "
           "its own X, Y, Z in mm)";
  if (!(s(1) > 1e-6 * s(0)))
    return "all " + std::to_string(pts.size()) +
           " phantom points lie on one line: the phantom is degenerate; a pose needs points "
           "spread over a plane or a volume (check the phantom's coordinates)";
  return "";
}

void view_correspondences(const Dataset& data, int view, std::vector<Eigen::Vector2d>* uv,
                          std::vector<Vec3>* X) {
  uv->clear();
  X->clear();
  for (const ImagePoint& p : data.views[view].points) {
    const auto it = data.phantom.find(p.id);
    if (it == data.phantom.end()) continue;
    uv->emplace_back(p.u, p.v);
    X->push_back(it->second);
  }
}

std::string degenerate_view_reason(const Dataset& data, int view) {
  std::vector<Eigen::Vector2d> uv;
  std::vector<Vec3> X;
  view_correspondences(data, view, &uv, &X);
  if (uv.size() < 2) return "";  // the point count check names it
  for (const Eigen::Vector2d& x : uv)
    if (!x.allFinite()) return "an image point is not finite";
  const Eigen::Vector2d s = spreads<2>(uv);
  if (s(0) < kMinSpreadPx)
    return "all " + std::to_string(uv.size()) + " image points lie within " + decimals(s(0), 2) +
           " px of one pixel (coincident): no pose can be computed";
  if (s(1) < kMinSpreadPx)
    return "its " + std::to_string(uv.size()) + " image points lie on one line (spread " +
           decimals(s(0), 1) + " px along it, " + decimals(s(1), 2) +
           " px across): the board is seen edge-on or only one row was detected";
  const Vec3 sx = spreads<3>(X);
  if (!(sx(1) > 1e-6 * sx(0)))
    return "the " + std::to_string(X.size()) +
           " phantom points it sees lie on one line: no pose can be computed";
  return "";
}

std::string check_angles_against_poses(const Dataset& data, const PoseSet& ps, bool as_notes,
                                std::vector<std::string>* notes, const Tolerances& tol) {
  const int n = int(ps.views.size());
  if (n < 2) return "";
  // All pairs, thinned to about 4000 for long runs.
  const int stride = std::max(1, int(std::ceil(double(n) * (n - 1) / 2 / 4000.0)));
  std::vector<std::pair<int, int>> pairs;
  int k = 0;
  for (int i = 0; i < n; ++i)
    for (int j = i + 1; j < n; ++j)
      if (k++ % stride == 0) pairs.push_back({i, j});

  double amin = 1e300, amax = -1e300, bmin = 1e300, bmax = -1e300, img_max = 0;
  for (int j : ps.views) {
    amin = std::min(amin, data.views[j].alpha_deg);
    amax = std::max(amax, data.views[j].alpha_deg);
    bmin = std::min(bmin, data.views[j].beta_deg);
    bmax = std::max(bmax, data.views[j].beta_deg);
  }
  for (const auto& [i, j] : pairs)
    img_max = std::max(img_max, rot_angle_deg(ps.R[i] * ps.R[j].transpose()));
  const Reading as_given{false, 1.0};
  const Reading as_radians{false, 1.0 / kDegToRad};
  const Reading readings[] = {{true, 1.0}, as_radians};  // swapped, radians
  if (amax - amin < tol.min_axis_step_deg && bmax - bmin < tol.min_axis_step_deg) {
    if (img_max > 2.0) {
      // A narrow sweep in radians also records "one orientation" (the file-side check
      // needs a wider spread): named when reading the angles as radians matches the images.
      const Mismatch mr = mismatch(data, ps, pairs, as_radians);
      const bool radians = (amax > amin || bmax > bmin) && mr.rms_deg <= kMaxAngleMismatchDeg;
      refuse_or_note(
          "every view records about the same angles (alpha " + decimals(amin, 2) + " .. " +
              decimals(amax, 2) + ", beta " + decimals(bmin, 2) + " .. " + decimals(bmax, 2) +
              " deg) while the images show the C-arm rotating by up to " + decimals(img_max, 1) +
              " deg between views (e.g. " + describe_view(data, ps.views[0]) + "): " +
              (radians ? "read as radians they match (" + decimals(mr.rms_deg, 2) +
                             " deg rms): the angles look like radians; give degrees"
                       : std::string("the angles were not recorded; give each view "
                                     "its console angles")),
          as_notes, notes);
    }
    return "angles: all views at one orientation";
  }
  const Mismatch m0 = mismatch(data, ps, pairs, as_given);
  const std::string summary = "angles: recorded vs imaged rotation between views " +
                              decimals(m0.rms_deg, 3) + " deg rms over " +
                              std::to_string(pairs.size()) + " pairs (limit " +
                              decimals(kMaxAngleMismatchDeg, 1) + ")";
  if (m0.rms_deg <= kMaxAngleMismatchDeg) return summary;
  const Reading* alt = nullptr;
  Mismatch ma;
  for (const Reading& rd : readings) {
    const Mismatch m = mismatch(data, ps, pairs, rd);
    if (m.rms_deg < ma.rms_deg) {
      ma = m;
      alt = &rd;
    }
  }
  std::string msg =
      "the rotations between views that the images show differ from what the "
      "recorded alpha, beta imply by " +
      decimals(m0.rms_deg, 1) + " deg rms over " + std::to_string(pairs.size()) +
      " view pairs (limit " + decimals(kMaxAngleMismatchDeg, 1) + "; worst " +
      describe_view(data, ps.views[m0.worst_i]) + " and " +
      describe_view(data, ps.views[m0.worst_j]) + ": recorded " + decimals(m0.worst_rec_deg, 1) +
      " deg apart, imaged " + decimals(m0.worst_img_deg, 1) + " deg, the two rotations " +
      decimals(m0.worst_err_deg, 1) + " deg apart)";
  if (alt && ma.rms_deg <= kMaxAngleMismatchDeg && ma.rms_deg < m0.rms_deg / 3) {
    if (alt->scale != 1.0)
      msg += "; read as radians they match (" + decimals(ma.rms_deg, 2) +
             " deg rms): the angles look like radians; give degrees";
    else
      msg += "; with alpha and beta exchanged they match (" + decimals(ma.rms_deg, 2) +
             " deg rms): the angles look swapped; alpha is the outer joint (the one that carries "
             "the other: LAO/RAO on a ceiling or floor gantry, the rotation about the horizontal "
             "arm on a mobile C-arm), beta the inner one (CRA/CAU; on a mobile C-arm the "
             "orbital rotation): docs/usage.md";
  } else {
    msg += "; check the units and the pairing of the angles with the images";
  }
  refuse_or_note(msg, as_notes, notes);
  return summary;
}

std::string check_magnification(const Dataset& data, const PoseSet& ps, bool as_notes,
                         std::vector<std::string>* notes) {
  std::vector<std::pair<int, double>> bad;
  std::vector<double> all;
  for (std::size_t j = 0; j < ps.views.size(); ++j) {
    const DatasetView& v = data.views[ps.views[j]];
    double z = 0;
    int cnt = 0;
    for (const ImagePoint& p : v.points) {
      const auto it = data.phantom.find(p.id);
      if (it == data.phantom.end()) continue;
      z += (ps.R[j] * it->second + ps.t[j]).z();
      ++cnt;
    }
    if (cnt == 0) continue;
    const double mag = v.sid_mm / (z / cnt);
    all.push_back(mag);
    if (!(mag >= kMinMagnification && mag <= kMaxMagnification)) bad.push_back({ps.views[j], mag});
  }
  if (all.empty()) return "";
  std::sort(all.begin(), all.end());
  const double med = all[all.size() / 2];
  const std::string summary = "magnification SID / source-to-phantom distance " +
                              decimals(all.front(), 3) + " .. " + decimals(all.back(), 3) +
                              " (limits " + decimals(kMinMagnification, 1) + " .. " +
                              decimals(kMaxMagnification, 1) + ")";
  if (bad.empty()) return summary;
  std::string cause;
  if (2 * bad.size() > all.size()) {
    const double ratio = med / 1.5;  // a typical magnification
    cause = "; the phantom is likely in the wrong units";
    if (ratio > 300 && ratio < 3000) cause += " (metres? give mm)";
    else if (ratio > 5 && ratio < 15) cause += " (cm? give mm)";
    else if (ratio > 15 && ratio < 40) cause += " (inches? give mm)";
    cause += ", or the SIDs are";
  } else {
    cause = "; check the SID of these views and the phantom";
  }
  std::string msg =
      "the magnification SID / (source-to-phantom distance) that the images imply "
      "is outside " +
      decimals(kMinMagnification, 1) + " .. " + decimals(kMaxMagnification, 1) + " in " +
      std::to_string(bad.size()) + " of " + std::to_string(all.size()) + " views (median " +
      num_g(med) + "; first " + describe_view(data, bad[0].first) + ": " + num_g(bad[0].second) +
      ")" + cause;
  refuse_or_note(msg, as_notes, notes);
  return summary;
}

std::string check_focal_against_sid(const Dataset& data, const PoseSet& ps,
                             const std::vector<ViewFocal>& extra, bool as_notes,
                             std::vector<std::string>* notes) {
  const double pitch = data.pixel_spacing_mm;
  if (ps.views.empty() || !(ps.f_px > 0)) return "";
  const double sid_main = data.views[ps.views[0]].sid_mm;
  std::string msg;
  int n_bad = 0;
  double worst = 1.0;
  bool judged = false;
  auto judge = [&](int view, double f_px) {
    const DatasetView& v = data.views[view];
    // With a pitch: f pitch / SID = 1 + delta / SID. Without: against the main group's f.
    const double ratio = pitch > 0 ? f_px * pitch / v.sid_mm : (f_px / ps.f_px) / (v.sid_mm / sid_main);
    if (!judged || std::fabs(ratio - 1) > std::fabs(worst - 1)) worst = ratio;
    judged = true;
    if (std::fabs(ratio - 1.0) <= kMaxFocalSidMismatch) return;
    if (n_bad++ == 0) {
      msg = describe_view(data, view) + ": the images give a focal length of " + decimals(f_px, 1) +
            " px, which " +
            (pitch > 0 ? "at the pixel spacing " + num_g(pitch) +
                             " mm is a source-to-detector "
                             "distance of " +
                             decimals(f_px * pitch, 1) + " mm"
                       : "scaled from the views at SID " + decimals(sid_main, 1) + " mm (f " +
                             decimals(ps.f_px, 1) + " px) means an SID of " +
                             decimals(sid_main * f_px / ps.f_px, 1) + " mm") +
            ", not the " + decimals(v.sid_mm, 1) + " mm given (a factor " + num_g(ratio) +
            "; the model allows " + decimals(100 * kMaxFocalSidMismatch, 0) + " %)";
      const double q = ratio;  // imaged / given
      if (q > 8 && q < 12) msg += "; the SID looks like cm: give mm";
      else if (q > 0.08 && q < 0.12) msg += "; the SID looks ten times too large";
    }
  };
  if (pitch > 0 && extra.empty()) judge(ps.views[0], ps.f_px);
  const int main_bad = n_bad;
  for (const ViewFocal& e : extra) judge(e.view, e.f_px);
  const std::string summary =
      !judged ? ""
              : std::string("focal: f ") +
                    (pitch > 0 ? "pitch / SID" : "/ f_main over SID / SID_main") + " worst " +
                    decimals(worst, 4) + " (limit 1 +- " + decimals(kMaxFocalSidMismatch, 2) + ")";
  if (n_bad == 0) return summary;
  if (main_bad > 0)
    msg += " (all " + std::to_string(ps.views.size()) + " views at this SID share the focal "
           "length; check the SID and image.pixel_spacing_mm)";
  else if (n_bad > 1)
    msg += "; " + std::to_string(n_bad - 1) + " more views disagree";
  refuse_or_note("SID inconsistent with the focal length and the pixel pitch: " + msg, as_notes,
                 notes);
  return summary;
}

}  // namespace carm::fit
