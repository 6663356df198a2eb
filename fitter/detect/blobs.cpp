#include "detect/blobs.hpp"

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>
#include <stdexcept>
#include <string>

namespace carm::fit {

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr int kMaxIterations = 20;
constexpr double kConvergedPx = 1e-4;
constexpr double kRingWidthPx = 3;  // the background ring outside the window, px

double median_abs(const cv::Mat& f) {
  std::vector<float> v;
  v.reserve(f.total() / 9 + 1);
  for (int y = 0; y < f.rows; y += 3) {
    const float* r = f.ptr<float>(y);
    for (int x = 0; x < f.cols; x += 3) v.push_back(std::abs(r[x]));
  }
  if (v.empty()) return 0;
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

// The background at a scale above the largest blob: the median of a coarse pyramid level
// (robust to the blobs, which cover a minority of it), interpolated back to full size.
cv::Mat smooth_background(const cv::Mat& f, double max_diameter_px) {
  const int levels = std::clamp(int(std::ceil(std::log2(std::max(2.0, max_diameter_px / 2)))), 1, 6);
  cv::Mat small = f;
  for (int i = 0; i < levels && small.cols >= 16 && small.rows >= 16; ++i) cv::pyrDown(small, small);
  cv::Mat med;
  cv::medianBlur(small, med, 5);
  cv::Mat bg;
  cv::resize(med, bg, f.size(), 0, 0, cv::INTER_LINEAR);
  return bg;
}

struct Refined {
  bool ok = false;
  bool crowded = false, at_border = false;
  Blob blob;
};

// The background-corrected centroid over a disc of radius rw kept centred on the estimate;
// the background is a plane fitted to the ring [rw + 1, rw + 1 + kRingWidthPx] outside
// it, excluding other components' pixels. `sign` +1: dark blobs.
Refined refine_centre(const cv::Mat& f, const cv::Mat& labels, int label, double u0, double v0,
                      double rw, double sign) {
  Refined out;
  const double ring_in = rw + 1, ring_out = rw + 1 + kRingWidthPx;
  double u = u0, v = v0;
  double plane[3] = {0, 0, 0};
  double ring_rms = 0, S = 0, Sww = 0;
  for (int it = 0; it < kMaxIterations; ++it) {
    const int x0 = int(std::floor(u - ring_out)), x1 = int(std::ceil(u + ring_out));
    const int y0 = int(std::floor(v - ring_out)), y1 = int(std::ceil(v + ring_out));
    if (x0 < 0 || y0 < 0 || x1 >= f.cols || y1 >= f.rows) {
      out.at_border = true;
      return out;
    }
    // Plane a + b dx + c dy through the ring (dx, dy about the estimate: well conditioned).
    double A[3][3] = {{0}}, B[3] = {0};
    int n_ring = 0, n_foreign = 0;
    for (int y = y0; y <= y1; ++y) {
      const float* fr = f.ptr<float>(y);
      const int* lr = labels.ptr<int>(y);
      for (int x = x0; x <= x1; ++x) {
        const double dx = x - u, dy = y - v, d = std::hypot(dx, dy);
        const bool foreign = lr[x] != 0 && lr[x] != label;
        if (d < ring_in) {
          if (foreign && d < rw + 0.5) {
            out.crowded = true;  // another blob inside the window would pull the centroid
            return out;
          }
          continue;
        }
        if (d > ring_out) continue;
        if (foreign || lr[x] == label) {
          n_foreign += foreign;
          continue;
        }
        const double g[3] = {1, dx, dy};
        for (int i = 0; i < 3; ++i) {
          for (int j = 0; j < 3; ++j) A[i][j] += g[i] * g[j];
          B[i] += g[i] * fr[x];
        }
        ++n_ring;
      }
    }
    if (n_ring < 12 || n_foreign > n_ring) {
      out.crowded = true;
      return out;
    }
    cv::Matx33d Am(&A[0][0]);
    cv::Vec3d Bv(B[0], B[1], B[2]), p;
    if (!cv::solve(Am, Bv, p, cv::DECOMP_CHOLESKY)) return out;
    for (int i = 0; i < 3; ++i) plane[i] = p[i];
    // Dark blobs attenuate the local beam multiplicatively: 1 - I / background is the
    // blob's own profile, even on a sloping background. Bright blobs: the difference.
    const bool ratio = sign > 0 && plane[0] > 0;
    double Su = 0, Sv = 0, ring_ss = 0;
    S = 0;
    Sww = 0;
    for (int y = y0; y <= y1; ++y) {
      const float* fr = f.ptr<float>(y);
      const int* lr = labels.ptr<int>(y);
      for (int x = x0; x <= x1; ++x) {
        const double dx = x - u, dy = y - v, d = std::hypot(dx, dy);
        const double bg = plane[0] + plane[1] * dx + plane[2] * dy;
        double s = sign * (bg - fr[x]);
        if (ratio) s /= plane[0];
        if (d >= ring_in && d <= ring_out && lr[x] == 0) ring_ss += s * s;
        const double w = std::clamp(rw + 0.5 - d, 0.0, 1.0);  // the disc's pixel coverage
        if (w <= 0) continue;
        S += w * s;
        Su += w * s * dx;
        Sv += w * s * dy;
        Sww += w * w * (dx * dx + dy * dy);
      }
    }
    ring_rms = std::sqrt(ring_ss / n_ring);
    if (!(S > 0)) return out;
    const double du = Su / S, dv = Sv / S;
    u += du;
    v += dv;
    if (std::hypot(u - u0, v - v0) > rw) return out;  // ran off: not one round blob
    if (std::hypot(du, dv) < kConvergedPx) break;
  }
  // Peak (the mean over the central pixels) and the area above half of it: the FWHM.
  const bool ratio = sign > 0 && plane[0] > 0;
  double peak_sum = 0;
  int peak_n = 0;
  std::vector<double> inside;
  const int x0 = int(std::floor(u - rw)), x1 = int(std::ceil(u + rw));
  const int y0 = int(std::floor(v - rw)), y1 = int(std::ceil(v + rw));
  for (int y = y0; y <= y1; ++y)
    for (int x = x0; x <= x1; ++x) {
      const double dx = x - u, dy = y - v, d = std::hypot(dx, dy);
      if (d > rw) continue;
      double s = sign * ((plane[0] + plane[1] * dx + plane[2] * dy) - f.at<float>(y, x));
      if (ratio) s /= plane[0];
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
  out.blob.quality = ring_rms * std::sqrt(0.5 * Sww) / S;
  out.ok = peak > 0;
  return out;
}

BlobDetection detect_polarity(const cv::Mat& f, const cv::Mat& bg, double sign, double min_d,
                              double max_d, const BlobOptions& opt) {
  BlobDetection out;
  out.dark = sign > 0;
  cv::Mat r = sign * (bg - f);
  cv::Mat rs;
  const double smooth_sigma = std::max(0.7, min_d / 4);
  cv::GaussianBlur(r, rs, cv::Size(), smooth_sigma, smooth_sigma, cv::BORDER_REPLICATE);
  out.noise_sigma = 1.4826 * median_abs(rs);
  const double threshold = opt.min_contrast_sigma * std::max(out.noise_sigma, 1e-12);
  cv::Mat mask = rs > threshold;
  cv::Mat labels, stats, centroids;
  const int n = cv::connectedComponentsWithStats(mask, labels, stats, centroids, 8, CV_32S);
  out.n_components = n - 1;
  const double min_area = std::max(3.0, 0.25 * kPi * min_d * min_d / 4);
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
    for (int y = by; y < by + bh; ++y) {
      const int* lr = labels.ptr<int>(y);
      for (int x = bx; x < bx + bw; ++x) {
        if (lr[x] != i) continue;
        m += 1;
        mu += x, mv += y, muu += double(x) * x, mvv += double(y) * y, muv += double(x) * y;
      }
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
    const double radius = std::sqrt(area / kPi);
    const double rw = radius + std::max(2.0, 0.3 * radius);
    const Refined ref = refine_centre(f, labels, i, mu, mv, rw, sign);
    if (ref.at_border) {
      ++out.n_at_border;
      continue;
    }
    if (ref.crowded) {
      ++out.n_overlapping;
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
      opt.max_diameter_px > 0 ? opt.max_diameter_px : std::max(min_d, std::min(f.cols, f.rows) / 5.0);
  const cv::Mat bg = smooth_background(f, max_d);
  if (opt.polarity == BlobPolarity::Dark) return detect_polarity(f, bg, +1, min_d, max_d, opt);
  if (opt.polarity == BlobPolarity::Bright) return detect_polarity(f, bg, -1, min_d, max_d, opt);
  BlobDetection dark = detect_polarity(f, bg, +1, min_d, max_d, opt);
  BlobDetection bright = detect_polarity(f, bg, -1, min_d, max_d, opt);
  return bright.blobs.size() > dark.blobs.size() ? bright : dark;
}

}  // namespace carm::fit
