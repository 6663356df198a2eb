// Dewarp-plate benchmark (issue 12, item 3): plate images rendered through the realistic
// intensifier (one homography leaves ~2 px, the 5-term model ~0.5 px), blobs detected,
// the lattice labelled and the polynomial dewarp fitted; the corrected points compared
// with the renderer's true undistorted positions, at the plate's holes and at held-out
// points, against the 5-term dewarp (dewarp.hpp) fitted to the same holes and against no
// dewarp, all in this run. Every figure is after removing each method's gauge: the best
// affine map to the truth for the plate dewarp (its gauge), the best homography for the
// 5-term dewarp and for no dewarp (the 5-term model's undistorted frame is a homography
// of the plate, and "one homography" is the figure). Prints a table; not a test.
//   build/bin/carm_bench_plate_dewarp [--views N] [--photons P]
#include <array>
#include <Eigen/Dense>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <string>
#include <vector>

#include "board/dewarp_plate.hpp"
#include "detect/blobs.hpp"
#include "detect/dewarp.hpp"
#include "detect/lattice_label.hpp"
#include "detect/plate_dewarp.hpp"
#include "xray_sim/dewarp_plate_render.hpp"
#include "xray_sim/xray_sim.hpp"

#include <opencv2/calib3d.hpp>

using namespace carm::fit;

namespace {

constexpr int kSize = 1024;

// The best homography a -> b (least squares, OpenCV) and the rms left.
double rms_after_homography(const std::vector<Eigen::Vector2d>& a,
                            const std::vector<Eigen::Vector2d>& b, cv::Mat* H) {
  std::vector<cv::Point2d> src, dst, mapped;
  for (size_t k = 0; k < a.size(); ++k) src.emplace_back(a[k].x(), a[k].y()), dst.emplace_back(b[k].x(), b[k].y());
  *H = cv::findHomography(src, dst, 0);
  cv::perspectiveTransform(src, mapped, *H);
  double ss = 0;
  for (size_t k = 0; k < src.size(); ++k) ss += std::pow(cv::norm(mapped[k] - dst[k]), 2);
  return std::sqrt(ss / double(src.size()));
}

Eigen::Vector2d apply_h(const cv::Mat& H, const Eigen::Vector2d& p) {
  std::vector<cv::Point2d> in{{p.x(), p.y()}}, out;
  cv::perspectiveTransform(in, out, H);
  return {out[0].x, out[0].y};
}

double ms_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

struct Row {
  double alpha, beta;
  int holes = 0, blobs = 0, labelled = 0, wrong = 0, degree = 0, outliers = 0;
  double blob_rms = 0, blob_rms_inliers = 0, cv = 0;
  double blob_bias = 0;  // |mean error vector| of the matched blob centres against truth
  double plate_none = 0, plate_five = 0, plate_poly = 0;  // rms at the plate points
  double held_none = 0, held_five = 0, held_poly = 0;     // rms at held-out points
  double ms_render = 0, ms_blobs = 0, ms_label = 0, ms_fit = 0;
  std::string refused;
};

Row run_view(double alpha, double beta, double photons, std::uint64_t seed) {
  Row r;
  r.alpha = alpha, r.beta = beta;
  const DewarpPlate plate;
  const PlateMount mount;
  XrayOptions xo;
  xo.width = xo.height = kSize;
  xo.supersample = 2;
  xo.photons = photons;
  xo.seed = seed;
  xo.intensifier = realistic_intensifier_for_view(alpha, beta, kSize, kSize);
  const Intensifier& ii = xo.intensifier;
  auto t0 = std::chrono::steady_clock::now();
  const cv::Mat img = render_dewarp_plate(plate, mount, xo);
  r.ms_render = ms_since(t0);
  const std::vector<PlateHoleImage> truth = plate_hole_images(plate, mount, ii, kSize, kSize, 0.0);
  r.holes = int(truth.size());
  t0 = std::chrono::steady_clock::now();
  BlobOptions bo;
  bo.polarity = BlobPolarity::Bright;
  const BlobDetection bd = detect_blobs(img, bo);
  r.ms_blobs = ms_since(t0);
  std::vector<Eigen::Vector2d> centres;
  for (const Blob& b : bd.blobs) centres.emplace_back(b.u, b.v);
  r.blobs = int(centres.size());
  // Each blob's true hole: the nearest true image position (holes are 15 px apart).
  std::vector<int> match(centres.size(), -1);
  double ss = 0;
  Eigen::Vector2d sum = Eigen::Vector2d::Zero();
  int nm = 0;
  for (size_t k = 0; k < centres.size(); ++k) {
    double best = 3.0;
    for (size_t t = 0; t < truth.size(); ++t) {
      const double d = (truth[t].image_px - centres[k]).norm();
      if (d < best) best = d, match[k] = int(t);
    }
    if (match[k] >= 0) ss += best * best, sum += centres[k] - truth[size_t(match[k])].image_px, ++nm;
  }
  r.blob_rms = nm ? std::sqrt(ss / nm) : 0;
  r.blob_bias = nm ? sum.norm() / nm : 0;
  t0 = std::chrono::steady_clock::now();
  const LatticeLabels L = label_lattice(centres, plate.lattice);
  r.ms_label = ms_since(t0);
  if (!L.ok) {
    r.refused = L.reason;
    return r;
  }
  r.labelled = L.n_labelled;
  int seed_k = -1;
  for (size_t k = 0; k < centres.size(); ++k)
    if (L.i[k] == 0 && L.j[k] == 0) seed_k = int(k);
  std::vector<Eigen::Vector2d> xy, q, und, seen;
  for (size_t k = 0; k < centres.size(); ++k) {
    if (L.i[k] == LatticeLabels::kUnlabelled || match[k] < 0 || match[seed_k] < 0) continue;
    const PlateHoleImage& h = truth[match[k]];
    const PlateHoleImage& s = truth[match[seed_k]];
    r.wrong += L.i[k] != h.i - s.i || L.j[k] != h.j - s.j;
    xy.push_back(lattice_position(plate.lattice, plate.pitch_mm, L.i[k], L.j[k]));
    q.push_back(centres[k]);
    und.push_back(h.undistorted_px);
    seen.push_back(h.image_px);
  }
  t0 = std::chrono::steady_clock::now();
  const PlateDewarpResult pd = fit_plate_dewarp(xy, q, kSize, kSize, bd.quality);
  r.ms_fit = ms_since(t0);
  r.degree = pd.dewarp.degree;
  r.cv = pd.cv_rms_px_chosen;
  if (!pd.ok) {
    r.refused = pd.reason;
    return r;
  }
  DewarpOptions fo;
  fo.max_rms_px = 1e6;  // measured, not guarded
  const DewarpResult five = fit_dewarp(xy, q, kSize, kSize, fo);
  // At the plate points.
  // At the plate dewarp's inliers (its outliers, blobs biased at the field's edge, are
  // counted apart).
  std::vector<Eigen::Vector2d> c_none, c_five, c_poly, und_in;
  for (size_t k = 0; k < q.size(); ++k) {
    if (!pd.inlier[k]) continue;
    c_none.push_back(q[k]);
    c_five.push_back(undistort(five.distortion, q[k]));
    c_poly.push_back(pd.dewarp.apply(q[k]));
    und_in.push_back(und[k]);
    r.blob_rms_inliers += (q[k] - seen[k]).squaredNorm();
  }
  r.blob_rms_inliers = std::sqrt(r.blob_rms_inliers / double(std::max<size_t>(und_in.size(), 1)));
  r.outliers = pd.n_points - pd.n_inliers;
  und = und_in;
  Eigen::Matrix<double, 2, 3> T_poly;
  cv::Mat H_none, H_five;
  r.plate_none = rms_after_homography(und, c_none, &H_none);
  r.plate_five = rms_after_homography(und, c_five, &H_five);
  r.plate_poly = rms_after_affine(und, c_poly, &T_poly);
  // Held out: random true points inside the plate's reach, through the same distortion.
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> U(0, kSize);
  double sn = 0, sf = 0, sp = 0;
  int n = 0;
  while (n < 3000) {
    const Eigen::Vector2d p(U(rng), U(rng));
    const Eigen::Vector2d z = intensifier_distort(ii, p);
    if (!pd.dewarp.covers(z, -8)) continue;
    sn += (apply_h(H_none, p) - z).squaredNorm();
    sf += (apply_h(H_five, p) - undistort(five.distortion, z)).squaredNorm();
    sp += (T_poly * p.homogeneous() - pd.dewarp.apply(z)).squaredNorm();
    ++n;
  }
  r.held_none = std::sqrt(sn / n), r.held_five = std::sqrt(sf / n), r.held_poly = std::sqrt(sp / n);
  return r;
}

}  // namespace

int main(int argc, char** argv) {
  int n_views = 5;
  double photons = 20000;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--views" && i + 1 < argc)
      n_views = std::atoi(argv[++i]);
    else if (a == "--photons" && i + 1 < argc)
      photons = std::atof(argv[++i]);
    else {
      std::fprintf(stderr, "usage: carm_bench_plate_dewarp [--views N] [--photons P]\n");
      return 2;
    }
  }
  // The first ten by hand (the lock-like +-90 among them), then a grid: alpha -75..75 by 15
  // crossed with beta -30, -10, 10, 30 (44 more), for the issue's >= 50 views.
  std::vector<std::array<double, 2>> views = {{0, 0},   {30, 20}, {-40, -25}, {60, -10},
                                              {-15, 35}, {90, 0},  {-90, 10},  {45, 30},
                                              {-60, -35}, {10, -30}};
  for (double b : {-30.0, -10.0, 10.0, 30.0})
    for (double a = -75; a <= 75; a += 15) views.push_back({a, b});
  n_views = std::max(1, std::min(n_views, int(views.size())));
  std::printf("dewarp plate: hexagonal, 6.2 mm pitch (15.5 px), 3 mm holes, 1024 x 1024, %g photons,"
              " realistic intensifier (xray_sim.hpp)\n\n", photons);
  std::printf("| view (a, b) | holes / blobs / labelled / wrong / outliers | blob rms px: all / inliers | degree | CV px |"
              " plate pts: none / 5-term / plate px | held-out: none / 5-term / plate px |"
              " ms render / blobs / label / fit |\n");
  std::printf("| --- | --- | --- | --- | --- | --- | --- | --- |\n");
  double worst_plate = 0, worst_held = 0, worst_bias = 0, worst_blob_rms = 0;
  int wrong = 0, refused = 0;
  for (int v = 0; v < n_views; ++v) {
    const Row r = run_view(views[v][0], views[v][1], photons, 100 + v);
    if (!r.refused.empty()) std::printf("(view %g, %g: %s)\n", r.alpha, r.beta, r.refused.c_str());
    std::printf("| %g, %g | %d / %d / %d / %d / %d | %.4f / %.4f | %d | %.4f | %.3f / %.3f / %.4f |"
                " %.3f / %.3f / %.4f | %.0f / %.0f / %.0f / %.0f |\n",
                r.alpha, r.beta, r.holes, r.blobs, r.labelled, r.wrong, r.outliers, r.blob_rms, r.blob_rms_inliers, r.degree, r.cv,
                r.plate_none, r.plate_five, r.plate_poly, r.held_none, r.held_five, r.held_poly,
                r.ms_render, r.ms_blobs, r.ms_label, r.ms_fit);
    std::fflush(stdout);
    worst_plate = std::max(worst_plate, r.plate_poly);
    worst_held = std::max(worst_held, r.held_poly);
    wrong += r.wrong;
    refused += !r.refused.empty();
    worst_bias = std::max(worst_bias, r.blob_bias);
    worst_blob_rms = std::max(worst_blob_rms, r.blob_rms);
  }
  std::printf("\n%d views, %d refused; worst plate-point rms %.4f px (target <= 0.05), worst"
              " held-out rms %.4f px (target <= 0.1), wrong labels %d; hole centres against"
              " truth: worst per-view bias %.4f px (target <= 0.05), worst per-view rms %.4f px"
              " (target <= 0.1)\n",
              n_views, refused, worst_plate, worst_held, wrong, worst_bias, worst_blob_rms);
  return 0;
}
