#include "detect/blobs.hpp"

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>
#include <stdexcept>
#include <string>

#include "geometry/geometry.hpp"  // kPi

namespace carm::fit {

namespace {

constexpr int kMaxIterations = 20;
constexpr double kConvergedPx = 1e-4;
constexpr double kPlaneMovePx = 0.05;  // refit the background plane past this move
constexpr double kRingWidthPx = 3;  // the background ring outside the window, px
// A ring whose residual about its plane exceeds this many pixel-noise sigmas, plus this
// fraction of the blob's own peak (a noise-free image, the blur's tail in the ring), is not
// a flat background: the soft edge of an intensifier's field (or a plate's) crosses it and
// pulls the centroid (holes within ~10 px of the field's edge: 0.62 px rms, the rest 0.04).
constexpr double kMaxRingRmsOverNoise = 2.5, kMaxRingRmsOverPeak = 0.1;

double median_value(const cv::Mat& f) {
  std::vector<float> v;
  v.reserve(f.total() / 9 + 1);
  for (int y = 0; y < f.rows; y += 3) {
    const float* r = f.ptr<float>(y);
    for (int x = 0; x < f.cols; x += 3) v.push_back(r[x]);
  }
  if (v.empty()) return 0;
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

// The pixel noise sigma from horizontal differences (robust: a dense pattern of blobs, such
// as a hole plate, would inflate a spread of the values themselves).
double pixel_noise_sigma(const cv::Mat& f) {
  std::vector<float> v;
  v.reserve(f.total() / 6 + 1);
  for (int y = 0; y < f.rows; y += 3) {
    const float* r = f.ptr<float>(y);
    for (int x = 0; x + 1 < f.cols; x += 2) v.push_back(std::abs(r[x + 1] - r[x]));
  }
  if (v.empty()) return 0;
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return 1.4826 * v[v.size() / 2] / std::sqrt(2.0);
}

// The background without the blobs: a closing (dark blobs) or opening (bright) of the
// smoothed image by a square a little larger than the largest blob, which removes the
// blobs but keeps larger structure, such as the edge of a plate, in place. Large squares
// work on an area-averaged copy (at most ~12 px), interpolated back.
cv::Mat blob_free_background(const cv::Mat& smoothed, double max_diameter_px, bool dark) {
  const int k = int(std::ceil(1.3 * max_diameter_px)) + 3;
  const int s = std::max(1, k / 12);
  cv::Mat small = smoothed;
  if (s > 1)
    cv::resize(smoothed, small, cv::Size((smoothed.cols + s - 1) / s, (smoothed.rows + s - 1) / s),
               0, 0, cv::INTER_AREA);
  const int ks = (k + s - 1) / s | 1;
  const cv::Mat box = cv::getStructuringElement(cv::MORPH_RECT, cv::Size(ks, ks));
  cv::Mat bg;
  cv::morphologyEx(small, bg, dark ? cv::MORPH_CLOSE : cv::MORPH_OPEN, box, cv::Point(-1, -1), 1,
                   cv::BORDER_REPLICATE);
  if (s > 1) cv::resize(bg, bg, smoothed.size(), 0, 0, cv::INTER_LINEAR);
  return bg;
}

// The local background: a plane a + b dx + c dy (dx, dy about (u, v)) fitted to the ring
// [ring_in, ring_out] without other components' pixels. Also the ring's rms about it, and
// whether another component reaches inside `rw` (it would pull the centroid).
struct RingPlane {
  bool ok = false, crowded = false, at_border = false;
  double a = 0, b = 0, c = 0, rms = 0;
  double u = 0, v = 0;  // where it was fitted
};

RingPlane fit_ring_plane(const cv::Mat& f, const cv::Mat& labels, int label, double u, double v,
                         double rw) {
  RingPlane out;
  out.u = u, out.v = v;
  const double ring_in = rw + 1, ring_out = rw + 1 + kRingWidthPx;
  const int x0 = int(std::floor(u - ring_out)), x1 = int(std::ceil(u + ring_out));
  const int y0 = int(std::floor(v - ring_out)), y1 = int(std::ceil(v + ring_out));
  if (x0 < 0 || y0 < 0 || x1 >= f.cols || y1 >= f.rows) {
    out.at_border = true;
    return out;
  }
  double A[3][3] = {{0}}, B[3] = {0}, ff = 0;
  int n_ring = 0, n_foreign = 0;
  const double win2 = (rw + 0.5) * (rw + 0.5), in2 = ring_in * ring_in, out2 = ring_out * ring_out;
  for (int y = y0; y <= y1; ++y) {
    const float* fr = f.ptr<float>(y);
    const int* lr = labels.ptr<int>(y);
    for (int x = x0; x <= x1; ++x) {
      const double dx = x - u, dy = y - v, d2 = dx * dx + dy * dy;
      const bool foreign = lr[x] != 0 && lr[x] != label;
      if (d2 < in2) {
        if (foreign && d2 < win2) {
          out.crowded = true;
          return out;
        }
        continue;
      }
      if (d2 > out2) continue;
      // The blob's own mask may reach into the ring (the mask is found on a smoothed copy,
      // the ring lies outside the profile of the image itself); other blobs' may not.
      if (foreign) {
        ++n_foreign;
        continue;
      }
      const double g[3] = {1, dx, dy};
      for (int i = 0; i < 3; ++i) {
        for (int j = 0; j < 3; ++j) A[i][j] += g[i] * g[j];
        B[i] += g[i] * fr[x];
      }
      ff += double(fr[x]) * fr[x];
      ++n_ring;
    }
  }
  if (n_ring < 12 || n_foreign > n_ring) {
    out.crowded = true;
    return out;
  }
  const cv::Matx33d Am(&A[0][0]);
  const cv::Vec3d Bv(B[0], B[1], B[2]);
  cv::Vec3d p;
  if (!cv::solve(Am, Bv, p, cv::DECOMP_CHOLESKY)) return out;
  out.a = p[0], out.b = p[1], out.c = p[2];
  // Residual sum of squares of a least-squares fit: f.f - p.B.
  out.rms = std::sqrt(std::max(0.0, ff - p.dot(Bv)) / n_ring);
  out.ok = true;
  return out;
}

struct Refined {
  bool ok = false;
  bool crowded = false, at_border = false;
  double snr = 0;       // the central value over its noise
  double ring_rms = 0;  // the background ring's residual about its plane (image units)
  double peak = 0;      // the blob's central value against the plane (image units)
  Blob blob;
};

// The background-corrected centroid over a disc of radius rw kept centred on the estimate
// (the disc's pixel coverage as the weight), iterated to a fixed point; the plane is refitted
// whenever the estimate has moved from where it was fitted. `sign` +1: dark blobs.
Refined refine_centre(const cv::Mat& f, const cv::Mat& labels, int label, double u0, double v0,
                      double rw, double sign) {
  Refined out;
  double u = u0, v = v0;
  RingPlane pl;
  double S = 0, Sww = 0;
  const double inner2 = std::max(0.0, rw - 0.5) * std::max(0.0, rw - 0.5), outer2 = (rw + 0.5) * (rw + 0.5);
  for (int it = 0; it < kMaxIterations; ++it) {
    if (it == 0 || std::hypot(u - pl.u, v - pl.v) > kPlaneMovePx) {
      pl = fit_ring_plane(f, labels, label, u, v, rw);
      if (!pl.ok) {
        out.crowded = pl.crowded, out.at_border = pl.at_border;
        return out;
      }
    }
    // Dark blobs attenuate the local beam multiplicatively: 1 - I / background is the
    // blob's own profile, even on a sloping background. Bright blobs: the difference.
    const double scale = sign > 0 && pl.a > 0 ? 1.0 / pl.a : 1.0;
    const double pu = pl.u, pv = pl.v;
    const int x0 = int(std::floor(u - rw - 0.5)), x1 = int(std::ceil(u + rw + 0.5));
    const int y0 = int(std::floor(v - rw - 0.5)), y1 = int(std::ceil(v + rw + 0.5));
    double Su = 0, Sv = 0;
    S = 0, Sww = 0;
    for (int y = y0; y <= y1; ++y) {
      const float* fr = f.ptr<float>(y);
      const double dy = y - v;
      for (int x = x0; x <= x1; ++x) {
        const double dx = x - u, d2 = dx * dx + dy * dy;
        if (d2 > outer2) continue;
        const double w = d2 <= inner2 ? 1.0 : std::clamp(rw + 0.5 - std::sqrt(d2), 0.0, 1.0);
        const double s = sign * (pl.a + pl.b * (x - pu) + pl.c * (y - pv) - fr[x]) * scale;
        S += w * s;
        Su += w * s * dx;
        Sv += w * s * dy;
        Sww += w * w * d2;
      }
    }
    if (!(S > 0)) return out;
    const double du = Su / S, dv = Sv / S;
    u += du;
    v += dv;
    if (std::hypot(u - u0, v - v0) > rw) return out;  // ran off: not one round blob
    if (std::hypot(du, dv) < kConvergedPx && std::hypot(u - pl.u, v - pl.v) <= kPlaneMovePx) break;
  }
  // Peak (the mean over the central pixels) and the area above half of it: the FWHM.
  const double scale = sign > 0 && pl.a > 0 ? 1.0 / pl.a : 1.0;
  double peak_sum = 0;
  int peak_n = 0;
  std::vector<double> inside;
  const int x0 = int(std::floor(u - rw)), x1 = int(std::ceil(u + rw));
  const int y0 = int(std::floor(v - rw)), y1 = int(std::ceil(v + rw));
  for (int y = y0; y <= y1; ++y)
    for (int x = x0; x <= x1; ++x) {
      const double dx = x - u, dy = y - v, d = std::hypot(dx, dy);
      if (d > rw) continue;
      const double s =
          sign * (pl.a + pl.b * (x - pl.u) + pl.c * (y - pl.v) - f.at<float>(y, x)) * scale;
      inside.push_back(s);
      if (d <= 1.0) peak_sum += s, ++peak_n;
    }
  const double peak = peak_n ? peak_sum / peak_n : 0;
  const double half_area = double(std::count_if(inside.begin(), inside.end(),
                                                [&](double s) { return s > 0.5 * peak; }));
  out.blob.u = u;
  out.blob.v = v;
  out.blob.contrast = peak;
  out.blob.diameter_px = 2 * std::sqrt(half_area / kPi);
  // Var(centroid) per axis = sigma^2 sum(w^2 dx^2) / S^2; both axes together.
  out.blob.quality = pl.rms * scale * std::sqrt(0.5 * Sww) / S;
  // The central value must stand above the ring's noise (averaged over the central pixels)
  // by the mask's own margin: a speck of noise or an edge's corner that passed the mask on
  // the smoothed copy does not.
  out.snr = peak_n && pl.rms > 0 ? peak / (pl.rms * scale / std::sqrt(double(peak_n))) : 0;
  out.ring_rms = pl.rms;
  out.peak = peak / scale;
  out.ok = peak > 0;
  return out;
}

BlobDetection detect_polarity(const cv::Mat& f, const cv::Mat& fs, double smooth_sigma,
                              double sign, double min_d, double max_d, const BlobOptions& opt) {
  BlobDetection out;
  out.dark = sign > 0;
  cv::Mat rs = sign * (blob_free_background(fs, max_d, sign > 0) - fs);
  // A closing lies on the noise's upper envelope (an opening on its lower): the residual's
  // median, over a background that covers most of the image, is that bias.
  rs -= median_value(rs);
  // White noise through a Gaussian of sigma s keeps 1 / (2 sqrt(pi) s) of its sigma.
  const double pixel_noise = pixel_noise_sigma(f);
  out.noise_sigma = pixel_noise / (2 * std::sqrt(kPi) * smooth_sigma);
  const double threshold = opt.min_contrast_sigma * std::max(out.noise_sigma, 1e-12);
  cv::Mat mask = rs > threshold;
  cv::Mat labels, stats, centroids;
  const int n = cv::connectedComponentsWithStats(mask, labels, stats, centroids, 8, CV_32S);
  out.n_components = n - 1;
  const double min_area = std::max(3.0, 0.25 * kPi * min_d * min_d / 4);
  // Specks below the smallest blob are noise: background for the windows and rings below.
  std::vector<int> keep(size_t(n), 0);
  for (int i = 1; i < n; ++i) keep[size_t(i)] = stats.at<int>(i, cv::CC_STAT_AREA) >= min_area ? i : 0;
  labels.forEach<int>([&](int& l, const int*) { l = keep[size_t(l)]; });
  const double max_area = 4.0 * kPi * max_d * max_d / 4;  // the mask reaches past the FWHM
  std::vector<double> sigmas;
  for (int i = 1; i < n; ++i) {
    const int area = stats.at<int>(i, cv::CC_STAT_AREA);
    if (area < min_area || area > max_area) {
      ++out.n_wrong_size;
      continue;
    }
    // The mask's moment ellipse: a round blob has axes in ratio 1; two touching, about 2.
    const int bx = stats.at<int>(i, cv::CC_STAT_LEFT), by = stats.at<int>(i, cv::CC_STAT_TOP);
    const int bw = stats.at<int>(i, cv::CC_STAT_WIDTH), bh = stats.at<int>(i, cv::CC_STAT_HEIGHT);
    double m = 0, mu = 0, mv = 0, muu = 0, mvv = 0, muv = 0;
    float peak = 0;
    for (int y = by; y < by + bh; ++y) {
      const int* lr = labels.ptr<int>(y);
      const float* rr = rs.ptr<float>(y);
      for (int x = bx; x < bx + bw; ++x) {
        if (lr[x] != i) continue;
        m += 1;
        mu += x, mv += y, muu += double(x) * x, mvv += double(y) * y, muv += double(x) * y;
        peak = std::max(peak, rr[x]);
      }
    }
    // The area above half the peak: the blob's size, whatever the threshold (the mask of a
    // strong blob reaches far into its blur).
    int half_area = 0;
    for (int y = by; y < by + bh; ++y) {
      const int* lr = labels.ptr<int>(y);
      const float* rr = rs.ptr<float>(y);
      for (int x = bx; x < bx + bw; ++x) half_area += lr[x] == i && rr[x] > 0.5f * peak;
    }
    mu /= m, mv /= m;
    const double cuu = muu / m - mu * mu, cvv = mvv / m - mv * mv, cuv = muv / m - mu * mv;
    const double tr = cuu + cvv, det = cuu * cvv - cuv * cuv;
    const double disc = std::sqrt(std::max(0.0, tr * tr / 4 - det));
    const double l1 = tr / 2 + disc, l2 = std::max(1e-9, tr / 2 - disc);
    const double elongation = std::sqrt(l1 / l2);
    if (elongation > 3.0) {
      ++out.n_wrong_size;  // a line or an edge, not blobs
      continue;
    }
    if (elongation > opt.max_elongation) {
      ++out.n_overlapping;
      continue;
    }
    const double rw = 1.2 * std::sqrt(half_area / kPi) + 2;
    Refined ref = refine_centre(f, labels, i, mu, mv, rw, sign);
    // Again with the window fitted to the measured profile (FWHM radius, plus the blur's
    // reach): the mask's extent depends on the threshold, and every pixel of window
    // beyond the profile only adds noise.
    if (ref.ok) {
      const double rw2 = std::max(2.0, 0.6 * ref.blob.diameter_px + 1.5);
      const Refined again = refine_centre(f, labels, i, ref.blob.u, ref.blob.v, rw2, sign);
      if (again.ok) ref = again;
    }
    if (ref.at_border) {
      ++out.n_at_border;
      continue;
    }
    if (ref.ok &&
        ref.ring_rms > kMaxRingRmsOverNoise * pixel_noise + kMaxRingRmsOverPeak * ref.peak) {
      ++out.n_uneven;
      continue;
    }
    if (ref.crowded) {
      ++out.n_overlapping;
      continue;
    }
    if (ref.ok && ref.snr < opt.min_contrast_sigma) {
      ++out.n_faint;
      continue;
    }
    if (!ref.ok || ref.blob.diameter_px < min_d || ref.blob.diameter_px > max_d) {
      ++out.n_wrong_size;
      continue;
    }
    out.blobs.push_back(ref.blob);
    sigmas.push_back(ref.blob.quality);
  }
  if (!sigmas.empty()) {
    std::nth_element(sigmas.begin(), sigmas.begin() + sigmas.size() / 2, sigmas.end());
    out.quality = sigmas[sigmas.size() / 2];
  }
  return out;
}

}  // namespace

void BlobOptions::validate() const {
  auto bad = [](const std::string& what) { throw std::invalid_argument(what); };
  if (!(min_diameter_px >= 0 && std::isfinite(min_diameter_px)))
    bad("blob min_diameter_px: must be a finite number >= 0 (0 = automatic)");
  if (!(max_diameter_px >= 0 && std::isfinite(max_diameter_px)))
    bad("blob max_diameter_px: must be a finite number >= 0 (0 = automatic)");
  if (min_diameter_px > 0 && max_diameter_px > 0 && max_diameter_px < min_diameter_px)
    bad("blob max_diameter_px: below min_diameter_px");
  if (!(min_contrast_sigma >= 1 && min_contrast_sigma <= 100))
    bad("blob min_contrast_sigma: must lie in [1, 100]");
  if (!(max_elongation >= 1.05 && max_elongation <= 3))
    bad("blob max_elongation: must lie in [1.05, 3]");
}

BlobDetection detect_blobs(const cv::Mat& image, const BlobOptions& opt) {
  opt.validate();
  const int type = image.type();
  if (image.empty() || (type != CV_8U && type != CV_16U && type != CV_16S && type != CV_32F))
    throw std::invalid_argument("detect_blobs: the image must be one channel of 8U, 16U, 16S or 32F");
  cv::Mat f;
  image.convertTo(f, CV_32F);
  const double min_d = opt.min_diameter_px > 0 ? opt.min_diameter_px : 2.5;
  const double max_d =
      opt.max_diameter_px > 0 ? opt.max_diameter_px : std::max(min_d, std::min(std::min(f.cols, f.rows) / 2.0, std::max(64.0, std::min(f.cols, f.rows) / 16.0)));
  // The mask is found on a smoothed copy (the noise down, small blobs kept).
  const double smooth_sigma = std::max(0.7, min_d / 4);
  cv::Mat fs;
  cv::GaussianBlur(f, fs, cv::Size(), smooth_sigma, smooth_sigma, cv::BORDER_REPLICATE);
  auto run = [&](double sign, double max_diameter) {
    return detect_polarity(f, fs, smooth_sigma, sign, min_d, max_diameter, opt);
  };
  BlobDetection best;
  if (opt.polarity != BlobPolarity::Auto) {
    best = run(opt.polarity == BlobPolarity::Dark ? +1 : -1, max_d);
  } else {
    BlobDetection dark = run(+1, max_d);
    BlobDetection bright = run(-1, max_d);
    best = bright.blobs.size() > dark.blobs.size() ? bright : dark;
  }
  if (opt.max_diameter_px > 0 || best.blobs.empty()) return best;
  // Automatic size: once more with the background's square fitted to the blobs found (1.6
  // times the largest): the generous first square takes a margin around any larger dark
  // structure, such as the edge of a plate, into the background's error, and loses the
  // blobs near it. The pass that accepts more blobs is kept.
  double largest = 0;
  for (const Blob& b : best.blobs) largest = std::max(largest, b.diameter_px);
  const double fitted = std::max(min_d, 1.6 * largest);
  if (fitted >= max_d) return best;
  BlobDetection again = run(best.dark ? +1 : -1, fitted);
  return again.blobs.size() >= best.blobs.size() ? again : best;
}

}  // namespace carm::fit
