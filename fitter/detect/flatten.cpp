#include "detect/flatten.hpp"

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>
#include <utility>
#include <vector>

#include "detect/crossings.hpp"

namespace carm::fit::detail {

namespace {

// Robust sigma of horizontal pixel differences of `f` where `mask` is set on both pixels.
double masked_noise_sigma(const cv::Mat& f, const cv::Mat& mask) {
  std::vector<double> d;
  d.reserve(size_t(f.rows) * f.cols / 12 + 1);
  for (int y = 0; y < f.rows; y += 4) {
    const float* r = f.ptr<float>(y);
    const unsigned char* m = mask.ptr<unsigned char>(y);
    for (int x = 0; x + 1 < f.cols; x += 3)
      if (m[x] && m[x + 1]) d.push_back(std::abs(double(r[x + 1]) - r[x]));
  }
  return 1.4826 * median(std::move(d)) / std::sqrt(2.0);
}

}  // namespace

Flattened flatten_background(const cv::Mat& raw, const cv::Mat& smoothed, double w,
                             double blur_sigma) {
  Flattened out;
  // The smoothed wire reaches w/2 + 2 sigma from its centre line; the window must see past
  // that from the middle of a crossing.
  const int half = int(std::ceil(0.5 * w + 2 * blur_sigma)) + 1;
  const cv::Mat box =
      cv::getStructuringElement(cv::MORPH_RECT, cv::Size(2 * half + 1, 2 * half + 1));
  cv::Mat bg;
  cv::morphologyEx(smoothed, bg, cv::MORPH_CLOSE, box, cv::Point(-1, -1), 1, cv::BORDER_REPLICATE);
  double lo = 0;
  cv::minMaxLoc(bg, &lo);
  out.exposed = cv::Mat(smoothed.size(), CV_8U, cv::Scalar(255));
  out.quanta = lo > 0;
  if (out.quanta) {
    // Bright field: a high percentile of the background.
    std::vector<float> lv;
    for (int y = 0; y < bg.rows; y += 7)
      for (int x = 0; x < bg.cols; x += 5) lv.push_back(bg.at<float>(y, x));
    const double bright = upper_rank(&lv, lv.size() * 95 / 100);
    cv::Mat open = bg >= bright / 6.0;
    // The penumbra and the closing's reach (nothing to erode in a field open everywhere).
    if (cv::countNonZero(open) < int(open.total())) cv::erode(open, out.exposed, box);
  }
  const int n_exposed = cv::countNonZero(out.exposed);
  out.exposed_fraction = double(n_exposed) / double(out.exposed.total());
  cv::subtract(smoothed, bg, bg);  // in place: the background is not needed any more
  out.flat = bg;
  if (n_exposed < int(out.exposed.total())) out.flat.setTo(0.0f, out.exposed == 0);
  // The smoothed image's noise, from the raw image's (uncorrelated) pixel noise.
  const double blur_gain = 1.0 / (2 * std::sqrt(kPi) * blur_sigma);
  out.blur_gain = blur_gain;
  if (out.exposed_fraction > 0.01)
    out.sigma = std::max(1e-6, masked_noise_sigma(raw, out.exposed) * blur_gain);
  return out;
}

}  // namespace carm::fit::detail
