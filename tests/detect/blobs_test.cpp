// The blob detector against truth it did not produce: spheres drawn here, independently of
// tools/xray_sim, as exact chord lengths under a parallel beam (so the true centre is the
// sphere's centre, with no perspective offset), supersampled, blurred, with Poisson noise.
#include "detect/blobs.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <opencv2/imgproc.hpp>
#include <random>

using namespace carm::fit;

namespace {

// The brief's targets for detected centres.
constexpr double kMaxBiasPx = 0.05;
constexpr double kMaxRmsPx = 0.1;
constexpr double kMatchPx = 2.0;  // a detection this close to a truth centre is its match

struct Sphere {
  double u, v, radius_px;
};

// Transmission exp(-mu 2 sqrt(r^2 - d^2)) per sub-sample (4 x 4 per pixel), blurred by a
// Gaussian of `blur` px, then Poisson counts of mean `photons` x transmission (CV_16U);
// photons 0: 1000 x the transmission itself (CV_32F, no noise). `bright` stores the
// complement (a display image).
cv::Mat draw_spheres(const std::vector<Sphere>& spheres, int w, int h, double mu_px,
                     double photons, double blur, bool bright, std::uint64_t seed) {
  constexpr int ss = 4;
  cv::Mat t(h, w, CV_64F, cv::Scalar(0.0));
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      double sum = 0;
      for (int j = 0; j < ss; ++j)
        for (int i = 0; i < ss; ++i) {
          const double px = x - 0.5 + (i + 0.5) / ss, py = y - 0.5 + (j + 0.5) / ss;
          double len = 0;
          for (const Sphere& s : spheres) {
            const double d2 = (px - s.u) * (px - s.u) + (py - s.v) * (py - s.v);
            if (d2 < s.radius_px * s.radius_px) len += 2 * std::sqrt(s.radius_px * s.radius_px - d2);
          }
          sum += std::exp(-mu_px * len);
        }
      t.at<double>(y, x) = sum / (ss * ss);
    }
  cv::GaussianBlur(t, t, cv::Size(), blur, blur, cv::BORDER_REPLICATE);
  if (photons <= 0) {
    cv::Mat f;
    t.convertTo(f, CV_32F, bright ? -1000.0 : 1000.0, bright ? 1000.0 : 0.0);
    return f;
  }
  std::mt19937_64 rng(seed);
  cv::Mat out(h, w, CV_16U);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const double v =
          std::min(65535.0, double(std::poisson_distribution<int>(photons * t.at<double>(y, x))(rng)));
      out.at<std::uint16_t>(y, x) = std::uint16_t(bright ? 65535 - v : v);
    }
  return out;
}

std::vector<Sphere> random_grid(int n, double pitch, double radius, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> jitter(-0.5, 0.5);
  std::vector<Sphere> s;
  for (int r = 0; r < n; ++r)
    for (int c = 0; c < n; ++c)
      s.push_back({pitch * (c + 1) + jitter(rng), pitch * (r + 1) + jitter(rng), radius});
  return s;
}

struct Score {
  int matched = 0, spurious = 0;
  double bias_u = 0, bias_v = 0, rms = 0;
};

Score score(const BlobDetection& d, const std::vector<Sphere>& truth) {
  Score s;
  double su = 0, sv = 0, ss = 0;
  for (const Blob& b : d.blobs) {
    const Sphere* best = nullptr;
    for (const Sphere& t : truth)
      if (std::hypot(b.u - t.u, b.v - t.v) < kMatchPx) best = &t;
    if (!best) {
      ++s.spurious;
      continue;
    }
    ++s.matched;
    su += b.u - best->u, sv += b.v - best->v;
    ss += (b.u - best->u) * (b.u - best->u) + (b.v - best->v) * (b.v - best->v);
  }
  if (s.matched) s.bias_u = su / s.matched, s.bias_v = sv / s.matched, s.rms = std::sqrt(ss / s.matched);
  return s;
}

}  // namespace

TEST(Blobs, SphereCentresAreUnbiasedAtSeveralSizes) {
  for (double radius : {2.5, 5.0, 10.0}) {
    const auto truth = random_grid(6, 8 * radius + 8, radius, 7);
    const int size = int((6 + 1) * (8 * radius + 8));
    const cv::Mat img = draw_spheres(truth, size, size, 0.6 / radius * 2, 20000, 0.65, false, 3);
    const BlobDetection d = detect_blobs(img, BlobOptions());
    const Score s = score(d, truth);
    SCOPED_TRACE("radius " + std::to_string(radius));
    std::printf("radius %.1f px: %d matched, bias (%.4f, %.4f), rms %.4f, quality %.4f px\n",
                radius, s.matched, s.bias_u, s.bias_v, s.rms, d.quality);
    EXPECT_TRUE(d.dark);
    EXPECT_EQ(s.matched, int(truth.size()));
    EXPECT_EQ(s.spurious, 0);
    EXPECT_LT(std::abs(s.bias_u), kMaxBiasPx);
    EXPECT_LT(std::abs(s.bias_v), kMaxBiasPx);
    EXPECT_LT(s.rms, kMaxRmsPx);
    // The quality figure is the estimated centre sigma: the same order as the measured one.
    EXPECT_GT(d.quality, 0.0);
    EXPECT_LT(d.quality, 4 * s.rms / std::sqrt(2.0) + 0.01);
    // The FWHM of a sphere's chord profile lies between its radius and its diameter.
    for (const Blob& b : d.blobs) {
      EXPECT_GT(b.diameter_px, radius);
      EXPECT_LT(b.diameter_px, 2 * radius + 1.5);
    }
  }
}

TEST(Blobs, NoiseFreeCentresAreExact) {
  // No noise, no quantisation (photons 0: the blurred transmission as float): what is left
  // is the method's own bias, far below the target.
  const auto truth = random_grid(4, 40, 6, 11);
  const BlobDetection d = detect_blobs(draw_spheres(truth, 200, 200, 0.1, 0, 0.65, false, 1), BlobOptions());
  const Score s = score(d, truth);
  EXPECT_EQ(s.matched, 16);
  EXPECT_LT(s.rms, 0.005);
}

TEST(Blobs, EitherPolarityAndAuto) {
  const auto truth = random_grid(5, 30, 4, 5);
  const cv::Mat dark = draw_spheres(truth, 180, 180, 0.15, 20000, 0.65, false, 9);
  const cv::Mat bright = draw_spheres(truth, 180, 180, 0.15, 20000, 0.65, true, 9);
  BlobOptions o;
  const BlobDetection a = detect_blobs(bright, o);
  EXPECT_FALSE(a.dark);
  const Score sa = score(a, truth);
  EXPECT_EQ(sa.matched, 25);
  EXPECT_LT(sa.rms, kMaxRmsPx);
  o.polarity = BlobPolarity::Dark;
  EXPECT_EQ(score(detect_blobs(dark, o), truth).matched, 25);
  EXPECT_EQ(detect_blobs(bright, o).blobs.size(), 0u);  // the wrong polarity finds nothing
  o.polarity = BlobPolarity::Bright;
  EXPECT_EQ(score(detect_blobs(bright, o), truth).matched, 25);
}

TEST(Blobs, TouchingBlobsAreRefusedNeverMerged) {
  // Two touching pairs and two isolated spheres.
  const std::vector<Sphere> truth = {{40, 40, 6}, {52.5, 40.3, 6}, {40, 110, 6},
                                     {47, 120, 6}, {120, 40, 6},   {120, 120, 6}};
  const cv::Mat img = draw_spheres(truth, 170, 170, 0.1, 20000, 0.65, false, 4);
  const BlobDetection d = detect_blobs(img, BlobOptions());
  const Score s = score(d, truth);
  EXPECT_EQ(s.spurious, 0);  // no merged centre between two spheres
  EXPECT_EQ(s.matched, 2);
  EXPECT_EQ(d.n_overlapping, 2);
}

TEST(Blobs, SizeRangeAndBorder) {
  const std::vector<Sphere> truth = {{40, 40, 3}, {110, 40, 9}, {40, 110, 3}, {110, 110, 9},
                                     {3, 80, 4}};  // the last one is cut by the image edge
  const cv::Mat img = draw_spheres(truth, 160, 160, 0.1, 20000, 0.65, false, 2);
  BlobOptions o;
  const BlobDetection all = detect_blobs(img, o);
  EXPECT_EQ(score(all, truth).matched, 4);
  EXPECT_EQ(all.n_at_border, 1);
  o.min_diameter_px = 10;  // only the large ones
  const BlobDetection large = detect_blobs(img, o);
  ASSERT_EQ(large.blobs.size(), 2u);
  for (const Blob& b : large.blobs) EXPECT_GT(b.diameter_px, 10);
  o.min_diameter_px = 0;
  o.max_diameter_px = 8;
  const BlobDetection small = detect_blobs(img, o);
  ASSERT_EQ(small.blobs.size(), 2u);
  for (const Blob& b : small.blobs) EXPECT_LT(b.diameter_px, 8);
}

TEST(Blobs, OptionsValidateByName) {
  BlobOptions o;
  o.min_diameter_px = 10;
  o.max_diameter_px = 5;
  EXPECT_THROW(o.validate(), std::invalid_argument);
  o = BlobOptions();
  o.max_elongation = 0.5;
  EXPECT_THROW(o.validate(), std::invalid_argument);
  EXPECT_THROW(detect_blobs(cv::Mat(10, 10, CV_8UC3), BlobOptions()), std::invalid_argument);
}
