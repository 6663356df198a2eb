#include "detect/crossings.hpp"

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>

namespace carm::fit::detail {

double median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

double noise_sigma(const cv::Mat& f) {
  std::vector<double> d;
  d.reserve(size_t(f.rows) * f.cols / 4 + 1);
  for (int y = 0; y < f.rows; y += 4) {
    const float* r = f.ptr<float>(y);
    for (int x = 0; x + 1 < f.cols; x += 3) d.push_back(std::abs(double(r[x + 1]) - r[x]));
  }
  return 1.4826 * median(d) / std::sqrt(2.0);
}

bool ring_test(const WireImage& c, Eigen::Vector2d x, Node* out) {
  const int N = 72;
  const double r = std::max(5.0, 2.5 * c.w);
  if (x.x() < r + 1 || x.y() < r + 1 || x.x() > c.g.cols - 2 - r || x.y() > c.g.rows - 2 - r)
    return false;
  double p[N];
  for (int k = 0; k < N; ++k) {
    const double t = 2 * kPi * k / N;
    p[k] = sample(c.g, x.x() + r * std::cos(t), x.y() + r * std::sin(t));
  }
  std::vector<double> pv(p, p + N);
  const double base = median(pv);
  const int H = N / 2;
  double q[H];
  for (int k = 0; k < H; ++k) q[k] = 0.5 * (p[k] + p[k + H]);
  // Deepest dip, then the deepest at least 25 degrees away (period 180 degrees).
  int a = int(std::min_element(q, q + H) - q);
  const int sep = int(25.0 / 180.0 * H + 0.5);
  int b = -1;
  for (int k = 0; k < H; ++k) {
    int d = std::abs(k - a);
    d = std::min(d, H - d);
    if (d < sep) continue;
    const bool local_min = q[k] <= q[(k + 1) % H] && q[k] <= q[(k + H - 1) % H];
    if (local_min && (b < 0 || q[k] < q[b])) b = k;
  }
  if (b < 0) return false;
  const double need = c.min_contrast_sigma * c.sig_g;
  double depth[2];
  int idx[2] = {a, b};
  double ang[2];
  for (int i = 0; i < 2; ++i) {
    const int k = idx[i];
    depth[i] = base - q[k];
    // Both arms of the wire must be dark on their own.
    if (base - p[k] < 0.5 * depth[i] || base - p[k + H] < 0.5 * depth[i]) return false;
    if (depth[i] < need) return false;
    const double y0 = q[(k + H - 1) % H], y1 = q[k], y2 = q[(k + 1) % H];
    const double den = y0 - 2 * y1 + y2;
    const double off = den > 0 ? 0.5 * (y0 - y2) / den : 0.0;
    ang[i] = (k + std::clamp(off, -0.5, 0.5)) * 2 * kPi / N;
  }
  // Between the arms the ring must come back up to the background: not a blob.
  for (int i = 0; i < 2; ++i) {
    const int k0 = std::min(a, b), k1 = std::max(a, b);
    const int mid = i == 0 ? (k0 + k1) / 2 : ((k1 + k0 + H) / 2) % H;
    if (base - q[mid] > 0.35 * std::min(depth[0], depth[1])) return false;
  }
  out->x = x;
  out->e[0] = Eigen::Vector2d(std::cos(ang[0]), std::sin(ang[0]));
  out->e[1] = Eigen::Vector2d(std::cos(ang[1]), std::sin(ang[1]));
  out->depth = 0.5 * (depth[0] + depth[1]);
  out->base = base;
  return true;
}

bool fit_wire(const WireImage& c, const Node& n, int which, double r1, double r2,
              Eigen::Vector2d* pt, Eigen::Vector2d* dir, double* rms, double* psig) {
  const Eigen::Vector2d e = n.e[which];
  const Eigen::Vector2d nn(-e.y(), e.x());
  const double h = std::max(3.0, 1.5 * c.w), ds = 0.5;
  std::vector<double> ts, ss;
  double m2 = 0, m0 = 0;
  for (double t = -r2; t <= r2; t += 1.0) {
    if (std::abs(t) < r1) continue;
    // Profiles that leave the image would be read from clamped pixels: skip them.
    const Eigen::Vector2d mid = n.x + t * e;
    const double m = h + 2.0;
    if (mid.x() < m || mid.y() < m || mid.x() > c.g.cols - 1 - m || mid.y() > c.g.rows - 1 - m)
      continue;
    double s0 = 0;
    bool good = true;
    double cen = 0;
    for (int it = 0; it < 2 && good; ++it) {
      double sw = 0, sws = 0, sws2 = 0;
      for (double s = -h; s <= h + 1e-9; s += ds) {
        const Eigen::Vector2d q = n.x + t * e + (s0 + s) * nn;
        const double d = n.base - sample(c.g, q.x(), q.y());
        if (d > 0) {
          sw += d;
          sws += d * s;
          sws2 += d * s * s;
        }
      }
      if (sw <= 0) {
        good = false;
        break;
      }
      cen = sws / sw;
      if (it == 1) {
        m2 += sws2 - sws * sws / sw;
        m0 += sw;
      }
      s0 += cen;
      if (std::abs(s0) > h) good = false;
    }
    if (!good) continue;
    ts.push_back(t);
    ss.push_back(s0);
  }
  if (ts.size() < 6) return false;
  // Least squares s = a + b t, then one pass without the samples beyond 3 sigma.
  double a = 0, b = 0, res = 0;
  for (int pass = 0; pass < 2; ++pass) {
    double St = 0, Ss = 0, Stt = 0, Sts = 0, N = 0;
    for (size_t i = 0; i < ts.size(); ++i) {
      if (pass == 1 && std::abs(ss[i] - a - b * ts[i]) > std::max(3 * res, 0.3)) continue;
      St += ts[i];
      Ss += ss[i];
      Stt += ts[i] * ts[i];
      Sts += ts[i] * ss[i];
      N += 1;
    }
    const double den = N * Stt - St * St;
    if (N < 6 || den <= 0) return false;
    b = (N * Sts - St * Ss) / den;
    a = (Ss - b * St) / N;
    double r2s = 0;
    for (size_t i = 0; i < ts.size(); ++i) r2s += std::pow(ss[i] - a - b * ts[i], 2);
    res = std::sqrt(r2s / double(ts.size()));
  }
  *pt = n.x + a * nn;
  *dir = (e + b * nn).normalized();
  *rms = res;
  *psig = m0 > 0 ? std::sqrt(std::max(0.0, m2 / m0)) : 0;
  return true;
}

bool intersect(const Eigen::Vector2d& p1, const Eigen::Vector2d& d1, const Eigen::Vector2d& p2,
               const Eigen::Vector2d& d2, Eigen::Vector2d* x) {
  const double den = d1.x() * d2.y() - d1.y() * d2.x();
  if (std::abs(den) < 0.2) return false;  // lines closer than ~11 degrees
  const Eigen::Vector2d w = p2 - p1;
  const double t = (w.x() * d2.y() - w.y() * d2.x()) / den;
  *x = p1 + t * d1;
  return true;
}

bool refine(const WireImage& c, Node* n, double r2_0, double r2_1) {
  const double sin_ang = std::abs(n->e[0].x() * n->e[1].y() - n->e[0].y() * n->e[1].x());
  if (sin_ang < 0.2) return false;
  const double h = std::max(3.0, 1.5 * c.w);
  const double r1 = (h + c.w) / sin_ang + 1.0;
  for (int pass = 0; pass < 2; ++pass) {
    Eigen::Vector2d p[2], d[2];
    double rms[2], ps[2];
    const double r2[2] = {r2_0, r2_1};
    for (int i = 0; i < 2; ++i) {
      if (r2[i] < r1 + 4) return false;
      if (!fit_wire(c, *n, i, r1, r2[i], &p[i], &d[i], &rms[i], &ps[i])) return false;
    }
    Eigen::Vector2d x;
    if (!intersect(p[0], d[0], p[1], d[1], &x)) return false;
    if ((x - n->x).norm() > 0.75 * c.w + 1.0) return false;
    n->x = x;
    n->e[0] = d[0];
    n->e[1] = d[1];
    n->rms = std::sqrt(0.5 * (rms[0] * rms[0] + rms[1] * rms[1]));
    n->prof_sigma = 0.5 * (ps[0] + ps[1]);
  }
  return true;
}

Candidates find_crossings(const WireImage& c) {
  Candidates out;
  cv::Mat gxx, gyy, gxy;
  cv::Sobel(c.g, gxx, CV_32F, 2, 0, 3);
  cv::Sobel(c.g, gyy, CV_32F, 0, 2, 3);
  cv::Sobel(c.g, gxy, CV_32F, 1, 1, 3);
  cv::Mat R(c.g.size(), CV_32F);
  for (int y = 0; y < R.rows; ++y) {
    const float *a = gxx.ptr<float>(y), *b = gyy.ptr<float>(y), *d = gxy.ptr<float>(y);
    float* r = R.ptr<float>(y);
    for (int x = 0; x < R.cols; ++x) {
      const float m = 0.5f * (a[x] + b[x]),
                  q = std::sqrt(0.25f * (a[x] - b[x]) * (a[x] - b[x]) + d[x] * d[x]);
      r[x] = m - q;  // smaller eigenvalue: large only where dark in every direction
    }
  }
  cv::Mat dil;
  const int k = 2 * int(std::max(2.0, c.w)) + 1;
  cv::dilate(R, dil, cv::getStructuringElement(cv::MORPH_RECT, cv::Size(k, k)));
  std::vector<double> rv;
  for (int y = 0; y < R.rows; y += 5)
    for (int x = 0; x < R.cols; x += 4) rv.push_back(std::abs(R.at<float>(y, x)));
  const double thr = 6.0 * 1.4826 * median(rv) + 1e-12;
  const int border = int(std::max(6.0, 3 * c.w));
  for (int y = border; y < R.rows - border; ++y) {
    const float* r = R.ptr<float>(y);
    const float* m = dil.ptr<float>(y);
    for (int x = border; x < R.cols - border; ++x) {
      if (r[x] < thr || r[x] < m[x]) continue;
      ++out.count;
      Node n;
      if (ring_test(c, Eigen::Vector2d(x, y), &n)) out.nodes.push_back(n);
    }
  }
  return out;
}

}  // namespace carm::fit::detail
