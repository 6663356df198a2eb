#include "detect/scale.hpp"

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>
#include <utility>
#include <vector>

#include "detect/crossings.hpp"

namespace carm::fit::detail {

namespace {

// The 99th percentile of the scale-normalised ridge responses of `img` at Gaussian sigma
// `s_level` (in `img`'s own pixels), over a grid of about 256 x 256 samples clear of a
// border of 3 sigma: dark = the larger Hessian eigenvalue (a dark line curves up across
// it), bright = minus the smaller. Multiplied by `norm` (sigma^1.5 in full-resolution px
// over the level's pixel size squared): a line whose profile has standard deviation s
// then responds most at sigma = s, for any s. The derivatives are Sobel's 3x3 kernels
// (a quarter of them), evaluated at the samples only.
// `scratch`: the blurred image's buffer, reused across scales (no fresh pages per call).
void ridge_percentiles(const cv::Mat& img, double s_level, double norm, cv::Mat* scratch,
                       double* dark, double* bright) {
  cv::Mat& g = *scratch;
  cv::GaussianBlur(img, g, cv::Size(0, 0), s_level, s_level, cv::BORDER_REPLICATE);
  const int edge = int(3 * s_level) + 2;
  const int step = std::max(1, img.rows / 256);
  const int nx = (g.cols - 2 * edge + step - 1) / step, ny = (g.rows - 2 * edge + step - 1) / step;
  std::vector<float> vd(size_t(std::max(0, nx) * std::max(0, ny))), vb(vd.size());
  const float fn = float(norm);
  for (int iy = 0; iy < ny; ++iy) {
    const int y = edge + iy * step;
    const float *a = g.ptr<float>(y - 1), *b = g.ptr<float>(y), *c = g.ptr<float>(y + 1);
    float *od = vd.data() + size_t(iy) * size_t(nx), *ob = vb.data() + size_t(iy) * size_t(nx);
    for (int ix = 0; ix < nx; ++ix) {  // indexed stores, no push_back: the loop vectorises
      const int x = edge + ix * step;
      auto dxx = [&](const float* r) { return r[x + 1] - 2 * r[x] + r[x - 1]; };
      const float gxx = 0.25f * (dxx(a) + 2 * dxx(b) + dxx(c));
      const float gyy = 0.25f * ((a[x - 1] + 2 * a[x] + a[x + 1]) - 2 * (b[x - 1] + 2 * b[x] + b[x + 1]) +
                                 (c[x - 1] + 2 * c[x] + c[x + 1]));
      const float gxy = 0.25f * (c[x + 1] - c[x - 1] - a[x + 1] + a[x - 1]);
      const float m = 0.5f * (gxx + gyy),
                  q = std::sqrt(0.25f * (gxx - gyy) * (gxx - gyy) + gxy * gxy);
      od[ix] = fn * (m + q);
      ob[ix] = -fn * (m - q);
    }
  }
  auto p99 = [](std::vector<float>& v) {
    return v.empty() ? 0.0 : double(upper_rank(&v, v.size() * 99 / 100));
  };
  *dark = p99(vd);
  *bright = p99(vb);
}

// Robust noise sigma of the raw image from horizontal pixel differences.
double pixel_noise(const cv::Mat& f) {
  std::vector<double> d;
  for (int y = 0; y < f.rows; y += 4) {
    const float* r = f.ptr<float>(y);
    for (int x = 0; x + 1 < f.cols; x += 3) d.push_back(std::abs(double(r[x + 1]) - r[x]));
  }
  return 1.4826 * median(std::move(d)) / std::sqrt(2.0);
}

// Profile sigmas 0.6 .. 7 px in steps of 2^(1/4), read on a pyramid level that keeps at
// least 0.5 level px of sigma (pyrDown's own kernel has a variance of 1 level px^2 below it).
constexpr int kLevels = 3;
std::vector<double> profile_sigmas() {
  std::vector<double> s;
  for (double x = 0.6; x <= 7.0; x *= std::pow(2.0, 0.25)) s.push_back(x);
  return s;
}
int level_of(double s) { return s >= 2.8 ? 2 : s >= 1.4 ? 1 : 0; }

// The ridge percentiles of `f` at every profile sigma (f's pyramid built here).
void ridge_scan(const cv::Mat& f, const std::vector<double>& sig, std::vector<double>* dark,
                std::vector<double>* bright) {
  std::vector<cv::Mat> img{f};
  std::vector<double> prior_var{0.0};  // blur of each level, in its own px^2
  for (int l = 1; l < kLevels; ++l) {
    cv::Mat a;
    cv::pyrDown(img.back(), a);
    img.push_back(a);
    prior_var.push_back(0.25 * prior_var.back() + 0.25);
  }
  std::vector<cv::Mat> scratch(kLevels);
  for (double s : sig) {
    const int l = level_of(s);
    const double lvl = double(1 << l);
    const double s_level = std::sqrt((s / lvl) * (s / lvl) - prior_var[size_t(l)]);
    const double norm = std::pow(s, 1.5) / (lvl * lvl);
    double d, b;
    ridge_percentiles(img[size_t(l)], s_level, norm, &scratch[size_t(l)], &d, &b);
    dark->push_back(d);
    bright->push_back(b);
  }
}

}  // namespace

WireScale estimate_wire_scale(const cv::Mat& f) {
  WireScale out;
  if (f.empty() || f.rows < 32 || f.cols < 32) return out;
  const std::vector<double> sig = profile_sigmas();
  // White noise through the same filters: what the response would be with no wire at all
  // (it dominates at small sigma in a low-dose image). Every filter is linear, so it is
  // computed once for unit sigma and scaled by the image's noise level.
  struct NoiseResponse {
    std::vector<double> dark, bright;
  };
  static const NoiseResponse unit = [&] {
    NoiseResponse r;
    cv::Mat noise(192, 192, CV_32F);
    cv::RNG rng(12345);
    rng.fill(noise, cv::RNG::NORMAL, 0.0, 1.0);
    ridge_scan(noise, sig, &r.dark, &r.bright);
    return r;
  }();
  const double level = pixel_noise(f);
  std::vector<double> sd, sb;
  ridge_scan(f, sig, &sd, &sb);
  for (size_t k = 0; k < sig.size(); ++k) {
    sd[k] -= level * unit.dark[k];
    sb[k] -= level * unit.bright[k];
  }
  // How far the strongest ridge stands above white noise's own, per polarity.
  auto over_noise = [&](const std::vector<double>& r, const std::vector<double>& u) {
    double m = 0;
    for (size_t k = 0; k < sig.size(); ++k)
      m = std::max(m, r[k] > 0 && !(level * u[k] > 0) ? HUGE_VAL : r[k] / (level * u[k]));
    return m;
  };
  out.over_noise_dark = over_noise(sd, unit.dark);
  out.over_noise_bright = over_noise(sb, unit.bright);
  // Every local maximum within half of the strongest, interpolated on log sigma (a
  // parabola through 3 steps).
  auto peaks = [&](const std::vector<double>& r, std::vector<double>* widths, double* strength) {
    const double top = *std::max_element(r.begin(), r.end());
    if (!(top > 0)) return;
    *strength = top;
    const int n = int(r.size());
    for (int k = 0; k < n; ++k) {
      const double y1 = r[size_t(k)];
      if (y1 < 0.5 * top || (k > 0 && r[size_t(k - 1)] >= y1) || (k + 1 < n && r[size_t(k + 1)] > y1))
        continue;
      double ls = std::log(sig[size_t(k)]);
      if (k > 0 && k + 1 < n) {
        const double y0 = r[size_t(k - 1)], y2 = r[size_t(k + 1)];
        const double den = y0 - 2 * y1 + y2;
        if (den < 0) ls += std::clamp(0.5 * (y0 - y2) / den, -0.5, 0.5) * std::log(2.0) / 4;
      }
      // Measured on rendered round wires of 3.5 - 10 px (blur 0.64 px): the response peaks
      // at sigma = 0.345 D, after about 0.5 px of blur taken out in quadrature. A flat
      // wire reads about 1.15x wider, well inside what the width's re-estimate corrects.
      const double s_best = std::exp(ls);
      widths->push_back(std::sqrt(std::max(0.0, s_best * s_best - 0.25)) / 0.345);
    }
  };
  peaks(sd, &out.widths_dark, &out.strength_dark);
  peaks(sb, &out.widths_bright, &out.strength_bright);
  return out;
}

}  // namespace carm::fit::detail
