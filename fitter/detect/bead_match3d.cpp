#include "detect/bead_match3d.hpp"

#include <opencv2/calib3d.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <stdexcept>

#include "util/decimals.hpp"

namespace carm::fit {

void BeadMatch3dOptions::validate() const {
  auto bad = [](const char* what) {
    throw std::invalid_argument(std::string("BeadMatch3dOptions::") + what);
  };
  if (!(size_tolerance > 0 && size_tolerance < 1)) bad("size_tolerance must be in (0, 1)");
  if (!(gate_px > 0 && hypothesis_gate_px >= gate_px && std::isfinite(hypothesis_gate_px)))
    bad("gate_px must be > 0 and hypothesis_gate_px >= gate_px (finite)");
  if (!(max_rms_px > 0 && max_rms_px <= gate_px)) bad("max_rms_px must be in (0, gate_px]");
  if (min_labels < 6) bad("min_labels must be >= 6 (a 9-parameter refit needs them)");
  if (min_margin < 1) bad("min_margin must be >= 1");
  if (!(clear_px >= 0 && std::isfinite(clear_px))) bad("clear_px must be finite and >= 0");
  if (!(merged_ratio > 1 && std::isfinite(merged_ratio))) bad("merged_ratio must be > 1");
  if (!(outlier_floor_px > 0 && std::isfinite(outlier_floor_px))) bad("outlier_floor_px must be > 0");
  if (!(max_focal_change > 0 && max_focal_change < 1)) bad("max_focal_change must be in (0, 1)");
  if (refine_hypotheses < 1) bad("refine_hypotheses must be >= 1");
}

namespace {

using Vec2 = Eigen::Vector2d;

// A pinhole camera with square pixels: the refit's 9 parameters.
struct Camera {
  Mat3 R = Mat3::Identity();
  Vec3 t = Vec3::Zero();
  double f = 1, u0 = 0, v0 = 0;
  // False when X is not in front of the source.
  bool project(const Vec3& X, Vec2* uv, double* depth = nullptr) const {
    const Vec3 c = R * X + t;
    if (!(c.z() > 1e-6)) return false;
    *uv = Vec2(f * c.x() / c.z() + u0, f * c.y() / c.z() + v0);
    if (depth) *depth = c.z();
    return true;
  }
  Mat34 matrix() const {
    Mat3 K;
    K << f, 0, u0, 0, f, v0, 0, 0, 1;
    Mat34 Rt;
    Rt << R, t;
    return K * Rt;
  }
};

struct Hypothesis {
  Camera cam;
  double score = 0;
  bool mirrored = false;
};

// The view in working coordinates: blobs mirrored in u when the hypothesis is.
struct View {
  std::vector<Vec2> uv;
  const std::vector<Blob>* blobs = nullptr;
};

struct Refined {
  Camera cam;
  bool mirrored = false;
  std::vector<int> blob_of;  // per bead index: blob index or -1
  int inliers = 0;
  double rms = 0;
  bool valid = false;
};

double median(std::vector<double> v) {
  if (v.empty()) return 0;
  const std::size_t h = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + h, v.end());
  return v[h];
}

int nearest_blob(const View& view, const Vec2& p, double* dist) {
  int best = -1;
  double bd = 1e300;
  for (std::size_t j = 0; j < view.uv.size(); ++j) {
    const double d = (view.uv[j] - p).squaredNorm();
    if (d < bd) bd = d, best = int(j);
  }
  *dist = std::sqrt(bd);
  return best;
}

// MSAC score of a pose: every bead's predicted projection against its nearest blob.
double score_pose(const Camera& cam, const BeadPhantom& ph, const View& view, double gate) {
  double s = 0;
  for (const Bead& b : ph.beads) {
    Vec2 p;
    if (!cam.project(b.position_mm, &p)) return -1;  // a pose with a bead behind the source
    double d;
    if (nearest_blob(view, p, &d) >= 0 && d < gate) s += 1.0 - (d * d) / (gate * gate);
  }
  return s;
}

// One-to-one assignment within `gate`: mutual nearest bead and blob.
std::vector<int> assign(const Camera& cam, const BeadPhantom& ph, const View& view, double gate) {
  const int n = int(ph.beads.size()), m = int(view.uv.size());
  std::vector<Vec2> pred(n);
  std::vector<bool> in_front(n);
  for (int k = 0; k < n; ++k) in_front[k] = cam.project(ph.beads[k].position_mm, &pred[k]);
  std::vector<int> blob_of(n, -1);
  for (int k = 0; k < n; ++k) {
    if (!in_front[k]) continue;
    double d;
    const int j = nearest_blob(view, pred[k], &d);
    if (j < 0 || d >= gate) continue;
    int back = -1;
    double bd = 1e300;
    for (int l = 0; l < n; ++l) {
      if (!in_front[l]) continue;
      const double e = (pred[l] - view.uv[j]).squaredNorm();
      if (e < bd) bd = e, back = l;
    }
    if (back == k) blob_of[k] = j;
  }
  (void)m;
  return blob_of;
}

// Gauss-Newton with damping on (rotation increment, t, f, u0, v0); weak priors hold f and
// the principal point near the nominal camera when few beads are matched.
double refit(Camera* cam, const Camera& nominal, double image_size, const BeadPhantom& ph,
             const View& view, const std::vector<int>& blob_of) {
  std::vector<int> ks;
  for (std::size_t k = 0; k < blob_of.size(); ++k)
    if (blob_of[k] >= 0) ks.push_back(int(k));
  const int n = int(ks.size());
  const double f_sigma = 0.1 * nominal.f, pp_sigma = 0.1 * image_size;
  auto residuals = [&](const Camera& c, Eigen::VectorXd* r) {
    r->resize(2 * n + 3);
    for (int i = 0; i < n; ++i) {
      Vec2 p;
      if (!c.project(ph.beads[ks[i]].position_mm, &p)) return false;
      r->segment<2>(2 * i) = p - view.uv[blob_of[ks[i]]];
    }
    (*r)(2 * n) = (c.f - nominal.f) / f_sigma;
    (*r)(2 * n + 1) = (c.u0 - nominal.u0) / pp_sigma;
    (*r)(2 * n + 2) = (c.v0 - nominal.v0) / pp_sigma;
    return true;
  };
  auto moved = [](const Camera& c, const Eigen::Matrix<double, 9, 1>& d) {
    Camera o = c;
    o.R = exp_so3(d.head<3>()) * c.R;
    o.t = c.t + d.segment<3>(3);
    o.f = c.f + d(6), o.u0 = c.u0 + d(7), o.v0 = c.v0 + d(8);
    return o;
  };
  Eigen::VectorXd r;
  if (!residuals(*cam, &r)) return -1;
  double cost = r.squaredNorm(), lambda = 1e-3;
  const double steps[9] = {1e-6, 1e-6, 1e-6, 1e-3, 1e-3, 1e-3, 1e-2, 1e-2, 1e-2};
  for (int it = 0; it < 30; ++it) {
    Eigen::MatrixXd J(r.size(), 9);
    for (int q = 0; q < 9; ++q) {
      Eigen::Matrix<double, 9, 1> d = Eigen::Matrix<double, 9, 1>::Zero();
      d(q) = steps[q];
      Eigen::VectorXd rq;
      if (!residuals(moved(*cam, d), &rq)) return -1;
      J.col(q) = (rq - r) / steps[q];
    }
    const Eigen::Matrix<double, 9, 9> A = J.transpose() * J;
    const Eigen::Matrix<double, 9, 1> g = J.transpose() * r;
    bool improved = false;
    for (int tries = 0; tries < 8 && !improved; ++tries) {
      Eigen::Matrix<double, 9, 9> Ad = A;
      Ad.diagonal() *= 1.0 + lambda;
      const Eigen::Matrix<double, 9, 1> d = Ad.ldlt().solve(-g);
      const Camera c2 = moved(*cam, d);
      Eigen::VectorXd r2;
      if (residuals(c2, &r2) && r2.squaredNorm() < cost) {
        const double gain = cost - r2.squaredNorm();
        *cam = c2, r = r2, cost = r2.squaredNorm(), lambda = std::max(lambda / 4, 1e-9);
        improved = true;
        if (gain < 1e-10 * (1 + cost)) it = 1000;
      } else {
        lambda *= 8;
      }
    }
    if (!improved) break;
  }
  double ss = 0;
  for (int i = 0; i < 2 * n; ++i) ss += r(i) * r(i);
  return n > 0 ? std::sqrt(ss / n) : -1;
}

// Assign, refit, shrink the gate to gate_px, until the assignment settles.
Refined refine(const Hypothesis& h, const Camera& nominal, double image_size,
               const BeadPhantom& ph, const View& view, const BeadMatch3dOptions& opt) {
  Refined out;
  out.cam = h.cam;
  out.mirrored = h.mirrored;
  double gate = opt.hypothesis_gate_px;
  std::vector<int> prev;
  for (int it = 0; it < 12; ++it) {
    std::vector<int> blob_of = assign(out.cam, ph, view, gate);
    const int n = int(std::count_if(blob_of.begin(), blob_of.end(), [](int j) { return j >= 0; }));
    if (n < 6) return out;
    const double rms = refit(&out.cam, nominal, image_size, ph, view, blob_of);
    if (rms < 0 || std::abs(out.cam.f / nominal.f - 1) > opt.max_focal_change) return out;
    const double next = std::max(opt.gate_px, std::min(gate, 4 * rms));
    if (blob_of == prev && next == gate) break;
    prev = blob_of, gate = next;
  }
  out.blob_of = assign(out.cam, ph, view, opt.gate_px);
  out.inliers = 0;
  double ss = 0;
  for (std::size_t k = 0; k < out.blob_of.size(); ++k) {
    if (out.blob_of[k] < 0) continue;
    Vec2 p;
    out.cam.project(ph.beads[k].position_mm, &p);
    ss += (p - view.uv[out.blob_of[k]]).squaredNorm();
    ++out.inliers;
  }
  out.rms = out.inliers ? std::sqrt(ss / out.inliers) : 0;
  out.valid = out.inliers >= 6;
  return out;
}

// Bead k's prediction comes within the two radii plus clear_px of another bead's.
bool predicted_near_another(const Camera& cam, const BeadPhantom& ph, int k,
                            const BeadMatch3dOptions& opt) {
  Vec2 pk, pl;
  double zk = 1, zl = 1;
  if (!cam.project(ph.beads[k].position_mm, &pk, &zk)) return false;
  const double rk = 0.5 * ph.beads[k].diameter_mm * cam.f / zk;
  for (std::size_t l = 0; l < ph.beads.size(); ++l)
    if (int(l) != k && cam.project(ph.beads[l].position_mm, &pl, &zl) &&
        (pk - pl).norm() < rk + 0.5 * ph.beads[l].diameter_mm * cam.f / zl + opt.clear_px)
      return true;
  return false;
}

// The assignment without the labels that could be wrong: a bead predicted next to another,
// a blob with another blob touching it, a blob too large or small for its bead (its size
// against the bead's projected one, over the median of its size class: blur widens small
// beads more), a blob off its prediction by more than 4.5 robust sigmas (at least
// outlier_floor_px).
std::vector<int> certain_labels(const Camera& cam, const std::vector<int>& blob_of,
                                const BeadPhantom& ph, const View& view,
                                const std::vector<Blob>& blobs, const BeadMatch3dOptions& opt) {
  const int n = int(ph.beads.size());
  std::vector<double> size(n, 0), resid(n, 0);
  std::map<double, std::vector<double>> class_ratio;
  std::vector<double> all_ratio, all_resid;
  for (int k = 0; k < n; ++k) {
    if (blob_of[k] < 0) continue;
    Vec2 p;
    double z = 1;
    cam.project(ph.beads[k].position_mm, &p, &z);
    size[k] = ph.beads[k].diameter_mm * cam.f / z;
    resid[k] = (p - view.uv[blob_of[k]]).norm();
    const double r = blobs[blob_of[k]].diameter_px / size[k];
    class_ratio[ph.beads[k].diameter_mm].push_back(r);
    all_ratio.push_back(r);
    all_resid.push_back(resid[k]);
  }
  const double all_gain = median(all_ratio);
  // Median |r| of a 2-D Gaussian is 1.177 sigma.
  const double limit = std::max(opt.outlier_floor_px, 4.5 * median(all_resid) / 1.177);
  std::vector<int> out(n, -1);
  for (int k = 0; k < n; ++k) {
    const int j = blob_of[k];
    if (j < 0 || predicted_near_another(cam, ph, k, opt) || resid[k] > limit) continue;
    const std::vector<double>& cr = class_ratio[ph.beads[k].diameter_mm];
    const double expect = (cr.size() >= 3 ? median(cr) : all_gain) * size[k];
    if (blobs[j].diameter_px > opt.merged_ratio * expect || blobs[j].diameter_px < expect / opt.merged_ratio)
      continue;
    bool touched = false;
    for (std::size_t o = 0; o < blobs.size() && !touched; ++o)
      touched = int(o) != j && (view.uv[o] - view.uv[j]).norm() <
                                   0.5 * (blobs[o].diameter_px + blobs[j].diameter_px) + opt.clear_px;
    if (!touched) out[k] = j;
  }
  return out;
}

// The camera in the image's own pixels: a mirrored hypothesis's u flipped back.
Mat34 image_camera(const Camera& cam, bool mirrored, int width) {
  Mat34 P = cam.matrix();
  if (mirrored) {
    Mat3 M;
    M << -1, 0, width - 1.0, 0, 1, 0, 0, 0, 1;
    P = M * P;
  }
  return P;
}

// Median distance between two cameras' predictions of the beads (image pixels).
double prediction_gap(const Mat34& A, const Mat34& B, const BeadPhantom& ph) {
  std::vector<double> d;
  for (const Bead& b : ph.beads) {
    Eigen::Vector2d pa, pb;
    if (project(A, b.position_mm, &pa) && project(B, b.position_mm, &pb)) d.push_back((pa - pb).norm());
  }
  return d.empty() ? 1e300 : median(d);
}

}  // namespace

BeadMatch3d match_beads_3d(const std::vector<Blob>& blobs, const BeadPhantom& phantom,
                           const BeadViewHint& hint, const BeadMatch3dOptions& opt) {
  opt.validate();
  if (phantom.layout != BeadLayout::Volume)
    throw std::invalid_argument("match_beads_3d: phantom '" + phantom.name + "' is not a 3-D (volume) phantom");
  if (!(hint.sid_mm > 0 && hint.pixel_pitch_mm > 0 && hint.width > 0 && hint.height > 0))
    throw std::invalid_argument("match_beads_3d: the hint needs SID, pixel pitch and image size > 0");
  std::vector<int> anchors;
  std::vector<double> small_d;
  for (std::size_t k = 0; k < phantom.beads.size(); ++k) {
    if (phantom.beads[k].anchor) anchors.push_back(int(k));
    else small_d.push_back(phantom.beads[k].diameter_mm);
  }
  if (anchors.size() < 2 || phantom.beads.size() < 6)
    throw std::invalid_argument("match_beads_3d: phantom '" + phantom.name +
                                "' needs at least 2 anchor beads and 6 beads in all");

  BeadMatch3d out;
  if (int(blobs.size()) < opt.min_labels) {
    out.reason = std::to_string(blobs.size()) + " blobs, fewer than the " +
                 std::to_string(opt.min_labels) + " beads a label set needs";
    return out;
  }

  // The image scale (px of blob diameter per mm of bead) by vote: every blob taken for
  // every anchor, and the median blob taken for a small bead, propose one; a scale's support
  // is the blobs that fit a small bead at it, plus the anchors some blob fits. (The median
  // alone fails when clutter outnumbers the beads.) Anchor candidates and the small blobs
  // that seed hypotheses are those that fit at the best scale.
  const double small_mm = median(small_d);
  auto fits = [&](const Blob& b, double scale, double d_mm) {
    return std::abs(b.diameter_px / (scale * d_mm) - 1) <= opt.size_tolerance;
  };
  std::vector<double> diam;
  for (const Blob& b : blobs) diam.push_back(b.diameter_px);
  std::vector<double> scales = {median(diam) / small_mm};
  for (const Blob& b : blobs)
    for (int a : anchors) scales.push_back(b.diameter_px / phantom.beads[a].diameter_mm);
  double px_per_mm = scales[0];
  int best_support = -1;
  for (double sc : scales) {
    int support = 0;
    for (const Blob& b : blobs) support += fits(b, sc, small_mm);
    for (int a : anchors)
      support += std::any_of(blobs.begin(), blobs.end(),
                             [&](const Blob& b) { return fits(b, sc, phantom.beads[a].diameter_mm); });
    if (support > best_support) best_support = support, px_per_mm = sc;
  }
  std::vector<std::vector<int>> cand(anchors.size());
  std::vector<bool> anchor_blob(blobs.size(), false), seed_blob(blobs.size(), false);
  for (std::size_t j = 0; j < blobs.size(); ++j) {
    for (std::size_t a = 0; a < anchors.size(); ++a)
      if (fits(blobs[j], px_per_mm, phantom.beads[anchors[a]].diameter_mm))
        cand[a].push_back(int(j)), anchor_blob[j] = true;
    seed_blob[j] = !anchor_blob[j] && fits(blobs[j], px_per_mm, small_mm);
  }

  Camera nominal;
  nominal.f = hint.sid_mm / hint.pixel_pitch_mm;
  nominal.u0 = 0.5 * (hint.width - 1), nominal.v0 = 0.5 * (hint.height - 1);
  const double image_size = std::max(hint.width, hint.height);
  const cv::Matx33d K(nominal.f, 0, nominal.u0, 0, nominal.f, nominal.v0, 0, 0, 1);

  // Hypotheses: P3P on (anchor a, anchor b, small bead k) <-> (blob, blob, small blob).
  std::vector<Hypothesis> hyps;
  View views[2];
  for (int mir = 0; mir < (opt.try_mirrored ? 2 : 1); ++mir) {
    View& view = views[mir];
    view.blobs = &blobs;
    for (const Blob& b : blobs) view.uv.emplace_back(mir ? hint.width - 1.0 - b.u : b.u, b.v);
    for (std::size_t a = 0; a < anchors.size(); ++a)
      for (std::size_t b = a + 1; b < anchors.size(); ++b)
        for (int ja : cand[a])
          for (int jb : cand[b]) {
            if (ja == jb) continue;
            for (std::size_t js = 0; js < blobs.size(); ++js) {
              if (!seed_blob[js]) continue;
              for (std::size_t k = 0; k < phantom.beads.size(); ++k) {
                if (phantom.beads[k].anchor) continue;
                const Vec3 X[3] = {phantom.beads[anchors[a]].position_mm,
                                   phantom.beads[anchors[b]].position_mm, phantom.beads[k].position_mm};
                const int J[3] = {ja, jb, int(js)};
                std::vector<cv::Point3d> obj;
                std::vector<cv::Point2d> img;
                for (int i = 0; i < 3; ++i) {
                  obj.emplace_back(X[i].x(), X[i].y(), X[i].z());
                  img.emplace_back(view.uv[J[i]].x(), view.uv[J[i]].y());
                }
                std::vector<cv::Mat> rvecs, tvecs;
                int ns = 0;
                try {
                  ns = cv::solveP3P(obj, img, K, cv::noArray(), rvecs, tvecs, cv::SOLVEPNP_P3P);
                } catch (const cv::Exception&) {
                  ns = 0;  // a degenerate triple (collinear rays)
                }
                for (int s = 0; s < ns; ++s) {
                  Hypothesis h;
                  h.mirrored = mir == 1;
                  h.cam = nominal;
                  const cv::Vec3d rv(rvecs[s]), tv(tvecs[s]);
                  h.cam.R = exp_so3(Vec3(rv[0], rv[1], rv[2]));
                  h.cam.t = Vec3(tv[0], tv[1], tv[2]);
                  h.score = score_pose(h.cam, phantom, view, opt.hypothesis_gate_px);
                  ++out.hypotheses;
                  if (h.score > 0) hyps.push_back(h);
                }
              }
            }
          }
  }
  if (out.hypotheses == 0) {
    std::string found;
    for (std::size_t a = 0; a < anchors.size(); ++a)
      found += (a ? ", " : "") + std::to_string(cand[a].size()) + " for the " +
               decimals(phantom.beads[anchors[a]].diameter_mm, 1) + " mm anchor";
    out.reason = "anchor beads not found: of " + std::to_string(blobs.size()) +
                 " blobs, " + found + " (two anchors must be in the image)";
    return out;
  }

  // Refine the best hypotheses; merge those that converge to the same camera.
  std::sort(hyps.begin(), hyps.end(), [](const Hypothesis& x, const Hypothesis& y) { return x.score > y.score; });
  if (int(hyps.size()) > opt.refine_hypotheses) hyps.resize(opt.refine_hypotheses);
  std::vector<Refined> sols;
  std::vector<Mat34> sol_P;
  for (const Hypothesis& h : hyps) {
    Refined r = refine(h, nominal, image_size, phantom, views[h.mirrored ? 1 : 0], opt);
    if (!r.valid) continue;
    const Mat34 P = image_camera(r.cam, r.mirrored, hint.width);
    bool same = false;
    for (std::size_t i = 0; i < sols.size() && !same; ++i)
      if (prediction_gap(P, sol_P[i], phantom) < 3 * opt.gate_px) {
        same = true;
        if (r.inliers > sols[i].inliers || (r.inliers == sols[i].inliers && r.rms < sols[i].rms))
          sols[i] = r, sol_P[i] = P;
      }
    if (!same) sols.push_back(r), sol_P.push_back(P);
  }
  if (sols.empty()) {
    out.reason = "no hypothesis from the anchors explains 6 beads (" + std::to_string(out.hypotheses) +
                 " poses tried): wrong phantom, SID or pixel pitch, or the anchors are hidden";
    return out;
  }
  std::size_t best = 0;
  for (std::size_t i = 1; i < sols.size(); ++i)
    if (sols[i].inliers > sols[best].inliers ||
        (sols[i].inliers == sols[best].inliers && sols[i].rms < sols[best].rms))
      best = i;
  const Refined& B = sols[best];
  out.inliers = B.inliers;
  for (std::size_t i = 0; i < sols.size(); ++i)
    if (i != best) out.runner_up = std::max(out.runner_up, sols[i].inliers);
  out.margin = out.inliers - out.runner_up;
  out.mirrored = B.mirrored;
  out.rms_px = B.rms;
  out.P = sol_P[best];

  const int need_margin = std::max(opt.min_margin, int(std::ceil(0.2 * out.inliers)));
  if (out.inliers < opt.min_labels) {
    out.reason = "the best labelling matches " + std::to_string(out.inliers) + " beads, fewer than " +
                 std::to_string(opt.min_labels) + " (too few beads visible, or not this phantom)";
    return out;
  }
  if (out.margin < need_margin) {
    out.reason = "ambiguous: two labellings fit, " + std::to_string(out.inliers) + " and " +
                 std::to_string(out.runner_up) + " beads (margin " + std::to_string(out.margin) +
                 " < " + std::to_string(need_margin) + "); the phantom looks symmetric from this view";
    return out;
  }

  // Labels that overlap, merge or sit off their prediction are left out rather than risked;
  // the camera is refitted without them, and the residual test repeated once.
  const View& view = views[B.mirrored ? 1 : 0];
  Camera cam = B.cam;
  std::vector<int> certain = B.blob_of;
  for (int pass = 0; pass < 2; ++pass) {
    certain = certain_labels(cam, B.blob_of, phantom, view, blobs, opt);
    if (int(std::count_if(certain.begin(), certain.end(), [](int j) { return j >= 0; })) < opt.min_labels) break;
    refit(&cam, nominal, image_size, phantom, view, certain);
  }
  double ss = 0;
  for (std::size_t k = 0; k < phantom.beads.size(); ++k) {
    Vec2 p;
    const bool front = cam.project(phantom.beads[k].position_mm, &p);
    const int j = certain[k];
    if (j >= 0) {
      BeadLabel lab;
      lab.blob = j;
      lab.bead_id = phantom.beads[k].id;
      lab.residual_px = (p - view.uv[j]).norm();
      ss += lab.residual_px * lab.residual_px;
      out.labels.push_back(lab);
    } else if ((B.blob_of[k] >= 0 || predicted_near_another(cam, phantom, int(k), opt)) && front &&
               p.x() > -0.5 && p.y() > -0.5 && p.x() < hint.width - 0.5 && p.y() < hint.height - 0.5) {
      out.uncertain_ids.push_back(phantom.beads[k].id);
    }
  }
  out.rms_px = out.labels.empty() ? 0 : std::sqrt(ss / double(out.labels.size()));
  out.P = image_camera(cam, B.mirrored, hint.width);
  std::sort(out.labels.begin(), out.labels.end(),
            [](const BeadLabel& x, const BeadLabel& y) { return x.bead_id < y.bead_id; });
  if (int(out.labels.size()) < opt.min_labels) {
    out.reason = std::to_string(out.labels.size()) + " certain labels, fewer than " +
                 std::to_string(opt.min_labels) + " (" + std::to_string(out.uncertain_ids.size()) +
                 " beads left out: overlapping, merged or off their predictions)";
    out.labels.clear();
    return out;
  }
  if (out.rms_px > opt.max_rms_px) {
    out.reason = "the labelling's refit leaves " + decimals(out.rms_px, 2) + " px rms, above " +
                 decimals(opt.max_rms_px, 2) + " px (distortion, or blobs off their beads)";
    out.labels.clear();
    return out;
  }
  out.ok = true;
  return out;
}

}  // namespace carm::fit
