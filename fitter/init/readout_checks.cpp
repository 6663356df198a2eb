#include "init/readout_checks.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <cstdio>

#include "init/input_checks.hpp"
#include "util/decimals.hpp"

namespace carm::fit {

namespace {

// The sign of det(P[:, :3]) of the view's DLT camera with the points in front (w > 0):
// +1 proper, -1 mirrored, 0 when the view cannot be judged.
int dlt_orientation(const Dataset& data, int view) {
  std::vector<Eigen::Vector2d> uv;
  std::vector<Vec3> X;
  view_correspondences(data, view, &uv, &X);
  const int n = int(X.size());
  if (n < kMinDltPoints) return 0;
  // Too flat a view: the DLT (and its determinant's sign) is not determined by a plane.
  Vec3 c = Vec3::Zero();
  for (const Vec3& x : X) c += x;
  c /= n;
  Mat3 S = Mat3::Zero();
  for (const Vec3& x : X) S += (x - c) * (x - c).transpose();
  const Vec3 ev = Eigen::SelfAdjointEigenSolver<Mat3>(S).eigenvalues();  // ascending
  if (!(ev(2) > 0) || std::sqrt(std::max(0.0, ev(0)) / ev(2)) < kMinDepthSpreadRatio) return 0;

  Mat34 P = linear_dlt(X, uv);
  // The points are in front of the source: their depths must share one sign, made positive.
  int front = 0;
  for (const Vec3& x : X) front += P.row(2).dot(x.homogeneous()) > 0 ? 1 : -1;
  if (std::abs(front) != n) return 0;  // depths of both signs: not a camera of these points
  if (front < 0) P = -P;
  double ss = 0;
  for (int i = 0; i < n; ++i) ss += ((P * X[i].homogeneous()).hnormalized() - uv[i]).squaredNorm();
  if (std::sqrt(ss / n) > kMaxDltRmsPx) return 0;
  return P.leftCols<3>().determinant() > 0 ? 1 : -1;
}

std::string view_list(const Dataset& data, const std::vector<int>& v) {
  std::string s = describe_view(data, v[0]);
  if (v.size() > 1) s += " and " + std::to_string(v.size() - 1) + " more";
  return s;
}

}  // namespace

ReadoutOrientation judge_readout_orientation(const Dataset& data, const std::vector<int>& views) {
  ReadoutOrientation r;
  for (int j : views) {
    const int o = dlt_orientation(data, j);
    if (o > 0) r.proper.push_back(j);
    else if (o < 0) r.mirrored.push_back(j);
    else ++r.not_judged;
  }
  return r;
}

std::string check_readout_orientation(const Dataset& data, const std::vector<int>& views,
                                      bool as_notes, std::vector<std::string>* notes) {
  bool planar = true;
  for (const auto& [id, X] : data.phantom)
    if (std::fabs(X.z()) > 1e-6) planar = false;
  if (planar) return "read-out: planar phantom, a mirrored image cannot be told (not judged)";
  const ReadoutOrientation r = judge_readout_orientation(data, views);
  const std::size_t judged = r.proper.size() + r.mirrored.size();
  const std::string summary = "read-out: " + std::to_string(judged) + " of " +
                              std::to_string(views.size()) + " views judged, " +
                              std::to_string(r.mirrored.size()) + " mirrored";
  if (r.mirrored.empty()) return summary;
  const std::string what =
      "a proper camera (u right, v down, the points in front of the source) has det > 0; a "
      "fit would return the mirror image of the room, wrong for every point off the "
      "phantom's centre plane";
  const std::string todo =
      "flip the images left-right (u' = width - 1 - u) or up-down (v' = height - 1 - v; the "
      "two differ only by a half turn of the detector, which the fit absorbs) before "
      "detection, or export them unmirrored (the console's display flip)";
  if (data.flipped_from != Readout::Proper) {
    // the points were flipped by the dataset's declaration: the declaration is wrong
    const std::string declared = readout_name(data.flipped_from);
    refuse_or_note("the declared read-out image.readout = \"" + declared +
                       "\" is contradicted by the 3-D phantom: with the points flipped as "
                       "declared, the camera det(P[:, :3]) is negative in " +
                       std::to_string(r.mirrored.size()) + " of " + std::to_string(judged) +
                       " views judged (e.g. " + describe_view(data, r.mirrored[0]) +
                       "), so the images are not mirrored that way; " + what +
                       "; remove the declaration (or --readout) or correct it",
                   as_notes, notes);
  } else if (r.proper.empty()) {
    refuse_or_note("the image read-out is mirrored (left-right or up-down): the 3-D phantom's "
                   "camera det(P[:, :3]) is negative in all " + std::to_string(judged) +
                       " views judged (e.g. " + describe_view(data, r.mirrored[0]) + "); " +
                       what + "; " + todo,
                   as_notes, notes);
  } else {
    refuse_or_note("some images are mirrored and others not: the 3-D phantom's camera "
                   "det(P[:, :3]) is negative in " + std::to_string(r.mirrored.size()) + " of " +
                       std::to_string(judged) + " views judged (" + view_list(data, r.mirrored) +
                       ") and positive in the others (" + view_list(data, r.proper) + "); " +
                       what + "; flip the mirrored images, or check that every view came "
                       "from the same console export",
                   as_notes, notes);
  }
  return summary;
}

std::string check_same_readout_views(const Dataset& data, const std::vector<int>& views,
                                     double f_px, bool as_notes, std::vector<std::string>* notes,
                                     const Tolerances& tol) {
  constexpr int kMinSharedPoints = 4;
  int pairs = 0, bad = 0, worst_i = -1, worst_j = -1;
  std::vector<int> in_bad_pair;
  double worst_excess = 0, worst_median = 0, worst_limit = 0;
  for (std::size_t a = 0; a < views.size(); ++a)
    for (std::size_t b = a + 1; b < views.size(); ++b) {
      const DatasetView &vi = data.views[views[a]], &vj = data.views[views[b]];
      const double d_angle = std::max(std::fabs(vi.alpha_deg - vj.alpha_deg),
                                      std::fabs(vi.beta_deg - vj.beta_deg));
      if (vi.setup != vj.setup || d_angle > tol.same_angle_deg ||
          std::fabs(vi.sid_mm - vj.sid_mm) > tol.same_sid_mm)
        continue;
      // Shared ids (both point lists are sorted by id in a dataset; not assumed here).
      std::vector<double> d;
      for (const ImagePoint& p : vi.points)
        for (const ImagePoint& q : vj.points)
          if (p.id == q.id) d.push_back(std::hypot(p.u - q.u, p.v - q.v));
      if (int(d.size()) < kMinSharedPoints) continue;
      ++pairs;
      std::nth_element(d.begin(), d.begin() + d.size() / 2, d.end());
      const double median = d[d.size() / 2];
      const double limit = kSameReadoutSlackPx + f_px * d_angle * kDegToRad;
      if (median <= limit) continue;
      ++bad;
      in_bad_pair.push_back(views[a]);
      in_bad_pair.push_back(views[b]);
      if (median - limit > worst_excess) {
        worst_excess = median - limit;
        worst_median = median;
        worst_limit = limit;
        worst_i = views[a];
        worst_j = views[b];
      }
    }
  const std::string summary = "same read-out: " + std::to_string(pairs) + " view pairs, " +
                              std::to_string(bad) + " disagree";
  if (bad == 0) return summary;
  // Most views in such pairs: the angles are wrong as a whole (not recorded, radians), which
  // check_angles_against_poses names better from the images.
  std::sort(in_bad_pair.begin(), in_bad_pair.end());
  const std::size_t n_bad_views =
      std::size_t(std::unique(in_bad_pair.begin(), in_bad_pair.end()) - in_bad_pair.begin());
  if (2 * n_bad_views > views.size()) return summary + " (most views: judged by the angle check)";
  refuse_or_note(std::to_string(bad) + " of " + std::to_string(pairs) +
                     " pairs of views with the same read-out (alpha, beta, SID) image the "
                     "standing phantom differently: e.g. " +
                     describe_view(data, worst_i) + " and " + describe_view(data, worst_j) +
                     " differ by " + decimals(worst_median, 1) +
                     " px (median over their shared points; limit " + decimals(worst_limit, 1) +
                     " px): the angles are likely missing (empty "
                     "angle tags recorded as 0) or wrong for some views, or the phantom moved; "
                     "give each view its console angles",
                 as_notes, notes);
  return summary;
}

}  // namespace carm::fit
