// Bead-plate detection against the renderer's truth: bias and RMS of the detected centres,
// wrong labels, views labelled or refused, over >= 50 rendered views of the two built-in
// plates (full, partial and oblique; raw and display-inverted), OpenCV's SimpleBlobDetector
// on the same views as the baseline; the perspective offset of a sphere's shadow centroid
// from its projected centre; blob detection speed on a plate view and on a hole-plate image
// of ~3400 holes at 15.5 px pitch, against SimpleBlobDetector in the same run.
//   carm_bench_plates [--supersample S] [--reps N]
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <map>
#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>
#include <string>
#include <vector>

#include "board/beads.hpp"
#include "detect/blobs.hpp"
#include "detect/detect.hpp"
#include "sim/sim.hpp"
#include "xray_sim/beads_render.hpp"

using namespace carm::fit;
using Clock = std::chrono::steady_clock;

namespace {

constexpr double kWrongLabelPx = 1.0;  // a label farther than this from its bead's truth
constexpr double kMatchPx = 2.0;       // the baseline's blobs: matched to the nearest truth

double ms_since(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

struct Errors {
  int n = 0, wrong = 0;
  double su = 0, sv = 0, ss = 0, max = 0;
  void add(double du, double dv) {
    ++n;
    su += du, sv += dv, ss += du * du + dv * dv;
    max = std::max(max, std::hypot(du, dv));
  }
  double bias_u() const { return n ? su / n : 0; }
  double bias_v() const { return n ? sv / n : 0; }
  double rms() const { return n ? std::sqrt(ss / n) : 0; }
};

// The centroid of a bead's noise-free, unblurred shadow 1 - exp(-mu L) over a fine grid of
// rays (independent of the detector): where an unbiased centroid estimator should land.
Eigen::Vector2d shadow_centroid(const BeadPhantom& one_bead, const Mat34& P, const Eigen::Vector2d& c,
                                double radius_px) {
  const double step = 0.1, reach = radius_px + 1;
  double s = 0, su = 0, sv = 0;
  for (double v = c.y() - reach; v <= c.y() + reach; v += step)
    for (double u = c.x() - reach; u <= c.x() + reach; u += step) {
      const double w = 1 - std::exp(-beads_line_integral(one_bead, P, u, v));
      s += w, su += w * u, sv += w * v;
    }
  return {su / s, sv / s};
}

struct View {
  std::string what;
  const BeadPhantom* plate;
  double alpha, beta;
  bool invert;
  cv::Rect crop;  // empty: the whole image
};

}  // namespace

int main(int argc, char** argv) {
  int supersample = 3, reps = 5;
  for (int i = 1; i + 1 < argc; i += 2) {
    if (!std::strcmp(argv[i], "--supersample")) supersample = std::atoi(argv[i + 1]);
    else if (!std::strcmp(argv[i], "--reps")) reps = std::atoi(argv[i + 1]);
  }
  const SimCarm carm = default_carm();
  const BeadPhantom marker = builtin_sphere_plate(true), symmetric = builtin_sphere_plate(false);
  std::vector<View> views;
  for (double a = -60; a <= 60; a += 15)
    for (double b : {-30.0, 0.0, 30.0}) {
      views.push_back({"marker", &marker, a, b, false, {}});
      views.push_back({"symmetric", &symmetric, a, b, a == 0, {}});
    }
  // Partial views of the marker plate: the image cropped through the plate.
  const int crops[][4] = {{0, 0, 620, 1024},   {0, 0, 1024, 420}, {560, 0, 464, 1024},
                          {0, 0, 640, 460},    {500, 0, 524, 520}, {0, 380, 1024, 644},
                          {0, 0, 560, 1024},   {430, 300, 594, 724}};
  for (const auto& c : crops)
    for (double a : {-20.0, 25.0}) views.push_back({"marker partial", &marker, a, 10, false, {c[0], c[1], c[2], c[3]}});
  XrayOptions xo;
  xo.supersample = supersample;
  std::printf("bench_plates: %zu views (default C-arm, SID 1000, 1024 px at 0.4 mm, %d x %d "
              "supersampling, 20000 quanta, 14 bits)\n", views.size(), supersample, supersample);
  Errors ours, base, ours_vs_shadow;
  std::map<std::string, int> refused;
  std::map<std::string, std::pair<int, int>> per_kind;  // labelled, views
  int n_partial_labelled = 0, base_missed = 0, truth_total = 0;
  double offset_max = 0, offset_sum = 0;
  int offset_n = 0;
  double render_ms = 0;
  cv::Mat timing_image;
  const Clock::time_point t_all = Clock::now();
  for (size_t k = 0; k < views.size(); ++k) {
    const View& w = views[k];
    const Mat34 P = carm.P(w.alpha, w.beta, 1000);
    xo.invert = w.invert;
    xo.seed = 1000 + k;
    const Clock::time_point t0 = Clock::now();
    cv::Mat img = render_beads(*w.plate, P, xo);
    render_ms += ms_since(t0);
    if (k == 0) timing_image = img.clone();
    Eigen::Vector2d off(0, 0);
    if (!w.crop.empty()) {
      img = img(w.crop).clone();
      off = Eigen::Vector2d(w.crop.x, w.crop.y);
    }
    // Truth: each bead's projected centre, in the (cropped) image.
    std::map<int, Eigen::Vector2d> truth;
    for (const Bead& b : w.plate->beads) {
      Eigen::Vector2d c;
      project(P, b.position_mm, &c);
      c -= off;
      if (c.x() > 12 && c.y() > 12 && c.x() < img.cols - 13 && c.y() < img.rows - 13) truth[b.id] = c;
    }
    truth_total += int(truth.size());
    DetectOptions o;
    const ViewDetection d = detect_plate_view(img, *w.plate, o);
    auto& pk = per_kind[w.what];
    ++pk.second;
    if (d.ok) {
      ++pk.first;
      n_partial_labelled += !w.crop.empty();
      for (const DetectedPoint& p : d.points) {
        Eigen::Vector2d c;
        project(P, bead_points(*w.plate).at(p.id), &c);
        c -= off;
        const double du = p.u - c.x(), dv = p.v - c.y();
        if (std::hypot(du, dv) > kWrongLabelPx) {
          ++ours.wrong;
          continue;
        }
        ours.add(du, dv);
      }
    } else {
      ++refused[d.reason.substr(0, 60)];
    }
    // The baseline: OpenCV's SimpleBlobDetector (dark blobs on a bright field), matched to
    // the nearest true centre.
    cv::SimpleBlobDetector::Params bp;
    bp.blobColor = w.invert ? 255 : 0;
    bp.minArea = 20;
    bp.maxArea = 2000;
    bp.filterByInertia = false;
    bp.filterByConvexity = false;
    cv::Mat img8;
    cv::normalize(img, img8, 0, 255, cv::NORM_MINMAX, CV_8U);
    std::vector<cv::KeyPoint> kp;
    cv::SimpleBlobDetector::create(bp)->detect(img8, kp);
    for (const auto& [id, c] : truth) {
      const cv::KeyPoint* best = nullptr;
      for (const cv::KeyPoint& q : kp)
        if (std::hypot(q.pt.x - c.x(), q.pt.y - c.y()) < kMatchPx &&
            (!best || std::hypot(q.pt.x - c.x(), q.pt.y - c.y()) < std::hypot(best->pt.x - c.x(), best->pt.y - c.y())))
          best = &q;
      if (best) base.add(best->pt.x - c.x(), best->pt.y - c.y());
      else ++base_missed;
    }
    // The perspective offset of the shadow centroid, on every fourth full view.
    if (w.crop.empty() && k % 4 == 0 && d.ok) {
      for (const DetectedPoint& p : d.points) {
        BeadPhantom one = *w.plate;
        const Bead* bead = nullptr;
        for (const Bead& b : w.plate->beads)
          if (b.id == p.id) bead = &b;
        one.beads = {*bead};
        one.material.substrate_thickness_mm = 0;
        Eigen::Vector2d c;
        project(P, bead->position_mm, &c);
        // Reach: the radius from the median FWHM (about 0.87 of the diameter), scaled to this bead.
        const Eigen::Vector2d sc = shadow_centroid(one, P, c, 0.6 * d.wire_diameter_px * bead->diameter_mm / 3.0 + 1);
        const double o2 = (sc - c).norm();
        offset_max = std::max(offset_max, o2), offset_sum += o2, ++offset_n;
        ours_vs_shadow.add(p.u - sc.x(), p.v - sc.y());
      }
    }
  }
  const double total_s = ms_since(t_all) / 1000;
  std::printf("\n%-17s %9s %7s\n", "views", "labelled", "of");
  for (const auto& [kind, c] : per_kind) std::printf("%-17s %9d %7d\n", kind.c_str(), c.first, c.second);
  std::printf("refusals:\n");
  for (const auto& [why, n] : refused) std::printf("  %3d x %s\n", n, why.c_str());
  std::printf("\ncentres against the projected sphere centres (%d beads labelled of %d in view):\n",
              ours.n + ours.wrong, truth_total);
  std::printf("%-28s %8s %8s %8s %8s %7s\n", "", "bias u", "bias v", "rms", "max", "wrong");
  std::printf("%-28s %8.4f %8.4f %8.4f %8.4f %7d\n", "carm (detect_plate_view)", ours.bias_u(),
              ours.bias_v(), ours.rms(), ours.max, ours.wrong);
  std::printf("%-28s %8.4f %8.4f %8.4f %8.4f %7s  (%d of %d matched)\n", "SimpleBlobDetector", base.bias_u(),
              base.bias_v(), base.rms(), base.max, "-", base.n, base.n + base_missed);
  std::printf("rms ratio carm / SimpleBlobDetector: %.3f\n", ours.rms() / base.rms());
  std::printf("\nperspective: shadow centroid - projected centre over %d beads: mean %.4f px, max "
              "%.4f px\n", offset_n, offset_n ? offset_sum / offset_n : 0.0, offset_max);
  std::printf("carm against the shadow centroids instead: bias (%.4f, %.4f), rms %.4f px\n",
              ours_vs_shadow.bias_u(), ours_vs_shadow.bias_v(), ours_vs_shadow.rms());
  std::printf("targets: bias <= 0.05 px, rms <= 0.1 px, 0 wrong labels: %s\n",
              std::abs(ours.bias_u()) <= 0.05 && std::abs(ours.bias_v()) <= 0.05 && ours.rms() <= 0.1 &&
                      ours.wrong == 0
                  ? "met"
                  : "NOT met");
  // Speed: the plate view, and a hole plate of ~3400 bright holes at 15.5 px pitch.
  cv::Mat holes(1024, 1024, CV_32F, cv::Scalar(0.25f));
  int n_holes = 0;
  for (int r = 0;; ++r) {
    const double y = 20 + r * 15.5 * std::sqrt(3.0) / 2;
    if (y > 1004) break;
    for (int c = 0;; ++c) {
      const double x = 20 + c * 15.5 + (r % 2) * 7.75;
      if (x > 1004) break;
      if (std::hypot(x - 511.5, y - 511.5) > 480) continue;  // the intensifier's round field
      cv::circle(holes, cv::Point(int(x * 16), int(y * 16)), 4 * 16, cv::Scalar(1.0), -1, cv::LINE_AA, 4);
      ++n_holes;
    }
  }
  cv::GaussianBlur(holes, holes, cv::Size(), 0.7, 0.7);
  cv::Mat noise(holes.size(), CV_32F);
  cv::randn(noise, 0, 0.01);
  holes = (holes + noise) * 10000;
  cv::Mat holes16;
  holes.convertTo(holes16, CV_16U);
  auto time_ms = [&](auto fn) {
    std::vector<double> t;
    for (int r = 0; r < reps; ++r) {
      const Clock::time_point t0 = Clock::now();
      fn();
      t.push_back(ms_since(t0));
    }
    std::sort(t.begin(), t.end());
    return t[t.size() / 2];
  };
  size_t n_plate = 0, n_found_holes = 0;
  BlobOptions bright;
  bright.polarity = BlobPolarity::Bright;
  const double plate_ms = time_ms([&] { n_plate = detect_blobs(timing_image, BlobOptions()).blobs.size(); });
  const double holes_ms = time_ms([&] { n_found_holes = detect_blobs(holes16, bright).blobs.size(); });
  BlobOptions sized = bright;
  sized.min_diameter_px = 5, sized.max_diameter_px = 12;
  const double holes_sized_ms = time_ms([&] { detect_blobs(holes16, sized); });
  cv::SimpleBlobDetector::Params hp;
  hp.blobColor = 255;
  hp.minArea = 10;
  hp.filterByInertia = hp.filterByConvexity = false;
  cv::Mat holes8, plate8;
  cv::normalize(holes16, holes8, 0, 255, cv::NORM_MINMAX, CV_8U);
  cv::normalize(timing_image, plate8, 0, 255, cv::NORM_MINMAX, CV_8U);
  size_t n_base_holes = 0;
  const double base_holes_ms = time_ms([&] {
    std::vector<cv::KeyPoint> kp;
    cv::SimpleBlobDetector::create(hp)->detect(holes8, kp);
    n_base_holes = kp.size();
  });
  cv::SimpleBlobDetector::Params pp;
  pp.blobColor = 0;
  pp.minArea = 20;
  pp.filterByInertia = pp.filterByConvexity = false;
  const double base_plate_ms = time_ms([&] {
    std::vector<cv::KeyPoint> kp;
    cv::SimpleBlobDetector::create(pp)->detect(plate8, kp);
  });
  std::printf("\nspeed, median of %d, 1024 x 1024, one thread of a shared machine:\n", reps);
  std::printf("  plate view:  detect_blobs %.1f ms (%zu blobs, auto polarity), SimpleBlobDetector %.1f ms: ratio %.2f\n",
              plate_ms, n_plate, base_plate_ms, plate_ms / base_plate_ms);
  std::printf("  hole plate:  detect_blobs %.1f ms (%zu of %d holes, bright), %.1f ms with the size given (5..12 px); "
              "SimpleBlobDetector %.1f ms (%zu): ratio %.2f\n",
              holes_ms, n_found_holes, n_holes, holes_sized_ms, base_holes_ms, n_base_holes, holes_ms / base_holes_ms);
  std::printf("  render_beads: %.0f ms per view (supersample %d)\n", render_ms / double(views.size()), supersample);
  std::printf("\ntotal %.0f s\n", total_s);
  return 0;
}
