#include "detect/crossings.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>
#include <utility>

namespace carm::fit::detail {

double median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

float upper_rank(std::vector<float>* v, size_t k) {
  const size_t n = v->size(), above = n - k;  // the wanted value and those above it
  std::vector<float> sub;
  constexpr size_t kStride = 32;
  sub.reserve(n / kStride + 1);
  for (size_t i = 0; i < n; i += kStride) sub.push_back((*v)[i]);
  // A threshold that leaves about twice `above` values over it, so that the true rank-k
  // value is over it unless the subsample is very unlike the whole.
  const size_t want = std::min(sub.size(), 2 * above / kStride + 16);
  if (want < sub.size()) {
    const size_t j = sub.size() - want;
    std::nth_element(sub.begin(), sub.begin() + j, sub.end());
    const float t = sub[j];
    std::vector<float> top;
    for (float x : *v)
      if (x >= t) top.push_back(x);
    if (top.size() >= above) {  // the top.size() largest values: rank k is in there
      const size_t r = top.size() - above;
      std::nth_element(top.begin(), top.begin() + r, top.end());
      return top[r];
    }
  }
  std::nth_element(v->begin(), v->begin() + k, v->end());
  return (*v)[k];
}

bool ring_test(const WireImage& c, Eigen::Vector2d x, Node* out) {
  const int N = 72;
  const double r = std::max(5.0, 2.5 * c.w);
  if (x.x() < r + 1 || x.y() < r + 1 || x.x() > c.g.cols - 2 - r || x.y() > c.g.rows - 2 - r)
    return false;
  if (!c.exposed.at<unsigned char>(int(x.y()), int(x.x()))) return false;
  // The ring's directions, computed once (every candidate of every image uses them).
  struct Ring {
    double cos_t[N], sin_t[N];
  };
  static const Ring ring = [] {
    Ring o;
    for (int k = 0; k < N; ++k) {
      const double t = 2 * kPi * k / N;
      o.cos_t[k] = std::cos(t);
      o.sin_t[k] = std::sin(t);
    }
    return o;
  }();
  double p[N], sorted[N];
  for (int k = 0; k < N; ++k)
    sorted[k] = p[k] = sample(c.flat, x.x() + r * ring.cos_t[k], x.y() + r * ring.sin_t[k]);
  std::nth_element(sorted, sorted + N / 2, sorted + N);  // the median, without a heap copy
  const double base = sorted[N / 2];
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
  // The board's wires are alike (obliquity changes their depths by < 1.5x): a catheter or a
  // rail across a wire is a crossing of unequal lines.
  if (std::max(depth[0], depth[1]) > 2.0 * std::min(depth[0], depth[1])) return false;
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
              Eigen::Vector2d* pt, Eigen::Vector2d* dir, double* rms, double* psig, int sides) {
  const Eigen::Vector2d e = n.e[which];
  const Eigen::Vector2d nn(-e.y(), e.x());
  const double h = std::max(3.0, 1.5 * c.w), ds = 0.5;
  // Profiles that leave the image would be read from clamped pixels: skip them.
  const double m = h + 2.0;
  auto usable = [&](double t) {
    if (std::abs(t) < r1 || (sides > 0 && t < 0) || (sides < 0 && t > 0)) return false;
    const Eigen::Vector2d mid = n.x + t * e;
    if (mid.x() < m || mid.y() < m || mid.x() > c.g.cols - 1 - m || mid.y() > c.g.rows - 1 - m)
      return false;
    for (double s : {-m, 0.0, m}) {  // the whole profile in the open beam
      const Eigen::Vector2d q = mid + s * nn;
      if (!c.exposed.at<unsigned char>(int(q.y() + 0.5), int(q.x() + 0.5))) return false;
    }
    return true;
  };
  // The background level under a profile sample: the node's plane, else its `base`.
  auto background = [&](const Eigen::Vector2d& q) {
    if (!n.has_bg_plane) return n.base;
    const Eigen::Vector2d d = q - n.bg_origin;
    return n.bg_plane(0) + n.bg_plane(1) * d.x() + n.bg_plane(2) * d.y();
  };
  std::vector<double> ts, ss;
  ts.reserve(size_t(2 * r2 + 2));
  ss.reserve(ts.capacity());
  double m2 = 0, m0 = 0;
  for (double t = -r2; t <= r2; t += 1.0) {
    if (!usable(t)) continue;
    double s0 = 0;
    bool good = true;
    double cen = 0;
    for (int it = 0; it < 2 && good; ++it) {
      // Darkness below the background across the wire; its centroid above half its peak,
      // where the wire, not the noise of its tails, carries the weight.
      double dd[64], peak = 0;
      int ns = 0;
      for (double s = -h; s <= h + 1e-9 && ns < 64; s += ds, ++ns) {
        const Eigen::Vector2d q = n.x + t * e + (s0 + s) * nn;
        dd[ns] = background(q) - sample(c.g, q.x(), q.y());
        peak = std::max(peak, dd[ns]);
      }
      // Both ends on the background plane (with lax_ends: at the same darkness), or the
      // profile crosses an edge (a bar, a shutter) that the plane cannot follow.
      const double tol = std::max(4 * c.sig_g, 0.2 * peak);
      if (c.lax_ends ? std::abs(dd[0] - dd[ns - 1]) > tol
                     : std::abs(dd[0]) > tol || std::abs(dd[ns - 1]) > tol) {
        good = false;
        break;
      }
      double sw = 0, sws = 0;
      double fw = 0, fws = 0, fws2 = 0;  // the whole dark profile: its width (psig)
      for (int k = 0; k < ns; ++k) {
        const double s = -h + k * ds, d = dd[k] - 0.5 * peak;
        if (d > 0) {
          sw += d;
          sws += d * s;
        }
        if (dd[k] > 0) {
          fw += dd[k];
          fws += dd[k] * s;
          fws2 += dd[k] * s * s;
        }
      }
      if (sw <= 0) {
        good = false;
        break;
      }
      cen = sws / sw;
      s0 += cen;
      if (std::abs(s0) > h) good = false;
      // Re-centred once, unless the window was already centred to 0.05 px.
      if (good && (it == 1 || std::abs(cen) < 0.05)) {
        m2 += fws2 - fws * fws / fw;
        m0 += fw;
        break;
      }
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

double wire_diameter(const WireImage& c, const Eigen::Vector2d& mid, const Eigen::Vector2d& dir,
                     double half) {
  const Eigen::Vector2d nn(-dir.y(), dir.x());
  const double ds = 0.25;
  std::vector<double> d;
  for (double s = -half; s <= half + 1e-9; s += ds) {
    const Eigen::Vector2d q = mid + s * nn;
    if (q.x() < 1 || q.y() < 1 || q.x() > c.g.cols - 2 || q.y() > c.g.rows - 2) return NAN;
    // Averaged over 3 px along the wire against the noise.
    double v = 0;
    for (double a = -1; a <= 1; a += 1)
      v += sample(c.flat, q.x() + a * dir.x(), q.y() + a * dir.y());
    d.push_back(-v / 3);
  }
  const int n = int(d.size());
  const int k = int(std::max_element(d.begin(), d.end()) - d.begin());
  const double base = 0.5 * (d.front() + d.back()), peak = d[size_t(k)] - base;
  if (!(peak > 8 * c.sig_g) || k == 0 || k == n - 1) return NAN;
  // Half-maximum crossings on both sides, interpolated.
  const double level = base + 0.5 * peak;
  int l = k, r = k;
  while (l > 0 && d[size_t(l)] > level) --l;
  while (r < n - 1 && d[size_t(r)] > level) ++r;
  if (l == 0 || r == n - 1) return NAN;
  const double xl = l + (level - d[size_t(l)]) / (d[size_t(l + 1)] - d[size_t(l)]);
  const double xr = r - (level - d[size_t(r)]) / (d[size_t(r - 1)] - d[size_t(r)]);
  const double fwhm = (xr - xl) * ds;
  // A round wire of diameter D alone: FWHM 0.866 D; a Gaussian blur alone: 2.355 sigma.
  const double blur = 2.355 * c.blur_sigma;
  return std::sqrt(std::max(0.0, fwhm * fwhm - blur * blur)) / 0.866;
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

bool fit_background(const WireImage& c, Node* n, double extent) {
  n->has_bg_plane = false;
  const double sin_ang = std::abs(n->e[0].x() * n->e[1].y() - n->e[0].y() * n->e[1].x());
  if (sin_ang < 0.2) return false;
  const double clear = (std::max(3.0, 1.5 * c.w) + 1.0) / sin_ang;  // off both wires
  std::vector<Eigen::Vector3d> at;                                  // (dx, dy, value)
  at.reserve(size_t(4 * (extent + 1) * (extent + 1)));
  for (double a = -extent; a <= extent; a += 1.0) {
    if (std::abs(a) < clear) continue;
    for (double b = -extent; b <= extent; b += 1.0) {
      if (std::abs(b) < clear) continue;
      const Eigen::Vector2d d = a * n->e[0] + b * n->e[1];
      const Eigen::Vector2d q = n->x + d;
      if (q.x() < 1 || q.y() < 1 || q.x() > c.g.cols - 2 || q.y() > c.g.rows - 2 ||
          !c.exposed.at<unsigned char>(int(q.y() + 0.5), int(q.x() + 0.5)))
        continue;
      at.emplace_back(d.x(), d.y(), sample(c.g, q.x(), q.y()));
    }
  }
  // Least squares, then once more without the samples beyond 3 sigma (a dot, a bar's edge).
  Eigen::Vector3d p = Eigen::Vector3d::Zero();
  double sig = 1e30;
  for (int pass = 0; pass < 2; ++pass) {
    Eigen::Matrix3d AtA = Eigen::Matrix3d::Zero();
    Eigen::Vector3d Atb = Eigen::Vector3d::Zero();
    for (const Eigen::Vector3d& s : at) {
      const Eigen::Vector3d a(1.0, s.x(), s.y());
      if (std::abs(s.z() - a.dot(p)) > 3 * sig) continue;
      AtA += a * a.transpose();
      Atb += a * s.z();
    }
    if (AtA(0, 0) < 8) return false;
    if (AtA(0, 0) >= 40) {
      p = AtA.ldlt().solve(Atb);
    } else {  // narrow cells (a steep view): the level alone
      p = Eigen::Vector3d(Atb(0) / AtA(0, 0), 0.0, 0.0);
    }
    double ss = 0;
    for (const Eigen::Vector3d& s : at)
      ss += std::pow(s.z() - Eigen::Vector3d(1.0, s.x(), s.y()).dot(p), 2);
    sig = std::max(std::sqrt(ss / double(at.size())), 1e-3 * c.sig_g);
  }
  n->bg_plane = p;
  n->bg_origin = n->x;
  n->has_bg_plane = true;
  return true;
}

bool refine(const WireImage& c, Node* n, double r2_0, double r2_1) {
  const double sin_ang = std::abs(n->e[0].x() * n->e[1].y() - n->e[0].y() * n->e[1].x());
  if (sin_ang < 0.2) return false;
  const double h = std::max(3.0, 1.5 * c.w);
  const double r1 = (h + c.w) / sin_ang + 1.0;
  // The cells' interiors out to 0.4 of the spacing (short of their dots): r2 is 0.7 of it.
  // Once: the passes move the node by a pixel at most, and the plane keeps its origin.
  if (!fit_background(c, n, 0.4 / 0.7 * std::min(r2_0, r2_1))) return false;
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

namespace {

// The smaller Hessian eigenvalue of a smoothed image: large only where it is dark in
// every direction (crossings and dots, not single wires). The second derivatives are
// cv::Sobel's 3x3 kernels with its border (reflect-101), summed in its order, so the values
// are the same to the bit, in one pass and without three derivative images.
cv::Mat dark_spot_response(const cv::Mat& g) {
  cv::Mat R(g.size(), CV_32F);
  const int W = g.cols, H = g.rows;
  auto reflect = [](int i, int n) {
    return std::clamp(i < 0 ? -i : i >= n ? 2 * n - 2 - i : i, 0, n - 1);
  };
  for (int y = 0; y < H; ++y) {
    const float *a = g.ptr<float>(reflect(y - 1, H)), *b = g.ptr<float>(y),
                *c = g.ptr<float>(reflect(y + 1, H));
    float* r = R.ptr<float>(y);
    auto at = [&](int x, int l, int h) {  // l, h: the columns left and right of x
      // Row pass, then column pass, as the separable filter does.
      const float xa = (a[l] + a[h]) - 2 * a[x], xb = (b[l] + b[h]) - 2 * b[x],
                  xc = (c[l] + c[h]) - 2 * c[x];
      const float sa = (a[l] + a[h]) + 2 * a[x], sb = (b[l] + b[h]) + 2 * b[x],
                  sc = (c[l] + c[h]) + 2 * c[x];
      const float gxx = (xa + xc) + 2 * xb, gyy = (sa + sc) - 2 * sb,
                  gxy = (c[h] - c[l]) - (a[h] - a[l]);
      const float m = 0.5f * (gxx + gyy),
                  q = std::sqrt(0.25f * (gxx - gyy) * (gxx - gyy) + gxy * gxy);
      r[x] = m - q;
    };
    at(0, reflect(-1, W), reflect(1, W));
    for (int x = 1; x < W - 1; ++x) at(x, x - 1, x + 1);
    if (W > 1) at(W - 1, W - 2, reflect(W, W));
  }
  return R;
}

// Robust sigma of the response to white noise of the image's level (fixed seed).
double response_noise(const WireImage& c) {
  cv::Mat noise(128, 128, CV_32F);
  cv::RNG rng(12345);
  rng.fill(noise, cv::RNG::NORMAL, 0.0, c.sig_g / c.blur_gain);
  cv::GaussianBlur(noise, noise, cv::Size(0, 0), c.blur_sigma, c.blur_sigma, cv::BORDER_REPLICATE);
  const cv::Mat R = dark_spot_response(noise);
  std::vector<double> v;
  for (int y = 8; y < R.rows - 8; ++y)
    for (int x = 8; x < R.cols - 8; ++x) v.push_back(std::abs(R.at<float>(y, x)));
  return 1.4826 * median(std::move(v));
}

// The response's 99.5th percentile over the image.
double top_response(const cv::Mat& R) {
  std::vector<float> all;
  for (int y = 0; y < R.rows; y += 5)
    for (int x = 0; x < R.cols; x += 4) all.push_back(R.at<float>(y, x));
  return upper_rank(&all, all.size() * 995 / 1000);
}

}  // namespace

Candidates find_crossings(const WireImage& c) {
  Candidates out;
  const cv::Mat R = dark_spot_response(c.flat);
  // A candidate is the largest response in the square of side 2 half + 1 about it (what a
  // dilation would give), tested only where the response passes the threshold.
  const int half = int(std::max(2.0, c.w));
  auto is_local_max = [&](int x, int y) {
    const float v = R.at<float>(y, x);
    for (int yy = y - 1; yy <= y + 1; ++yy) {  // the next pixels first: most fail there
      const float* r = R.ptr<float>(yy);
      if (r[x - 1] > v || r[x] > v || r[x + 1] > v) return false;
    }
    for (int yy = y - half; yy <= y + half; ++yy) {
      const float* r = R.ptr<float>(yy);
      for (int xx = x - half; xx <= x + half; ++xx)
        if (r[xx] > v) return false;
    }
    return true;
  };
  // Threshold: 6 robust sigmas of the response to the image's noise alone (measured on
  // white noise of the same level through the same filters: a dense oblique grid leaves
  // too little background to measure it on), and at least a tenth of the strongest
  // responses (crossings), for images with next to no noise.
  const double thr = std::max(6.0 * response_noise(c), 0.1 * top_response(R)) + 1e-12;
  const int border = int(std::max(6.0, 3 * c.w));  // >= half: the square is inside R
  for (int y = border; y < R.rows - border; ++y) {
    const float* r = R.ptr<float>(y);
    for (int x = border; x < R.cols - border; ++x) {
      if (r[x] < thr || !is_local_max(x, y)) continue;
      ++out.count;
      Node n;
      if (ring_test(c, Eigen::Vector2d(x, y), &n)) out.nodes.push_back(n);
    }
  }
  return out;
}

}  // namespace carm::fit::detail
