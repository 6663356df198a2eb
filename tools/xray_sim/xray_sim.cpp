#include "xray_sim/xray_sim.hpp"

#include "xray_sim/xray_render.hpp"

#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <opencv2/core/utility.hpp>
#include <opencv2/imgproc.hpp>
#include <random>

#include "geometry/geometry.hpp"  // kPi, kDegToRad

namespace carm::fit {

using detail::Camera;
using detail::normalise_sign;

void XrayOptions::validate() const {
  auto bad = [](const char* what) {
    throw std::invalid_argument(std::string("x-ray option ") + what);
  };
  if (width < 8 || height < 8 || width > 16384 || height > 16384)
    bad("width/height must be 8..16384 px");
  if (supersample < 1 || supersample > 16) bad("supersample must be 1..16");
  if (!(photons >= 0) || !std::isfinite(photons)) bad("photons must be >= 0");
  if (!(focal_blur_px >= 0) || !(detector_blur_px >= 0)) bad("blur sigmas must be >= 0");
  if (bits < 8 || bits > 16) bad("bits must be 8..16");
  if (!(full_scale > 0 && full_scale <= 1)) bad("full_scale must be in (0, 1]");
  if (!(collimate == 0 || (collimate >= 0.05 && collimate <= 1)))
    bad("collimate must be 0 (none) or an open fraction in 0.05..1");
  if (!(clutter >= 0 && clutter <= 20)) bad("clutter must be an amplitude in 0..20");
}

namespace {

// Board items binned on a square grid over the board plane, so each ray tests a handful.
// A wire with its frame precomputed: ends, unit direction e, normal n, length, half width
// (the radius of a round wire, half the side of a flat one) and its square.
struct Rod {
  double ax, ay, ex, ey, nx, ny, L, rho, rho2, reach;
};

// Length of the ray (unit direction with components dn across the wire and dz normal to the
// board) inside the wire's cross-section, the ray meeting the board plane at signed offset
// `off` from the wire's centre line.
double round_chord(double off, double dn, double dz, double rho2) {
  // In the plane normal to the rod the ray's direction is (dn, dz); its distance to the
  // axis is |off| |dz| / |(dn, dz)|; chord in that plane / |(dn, dz)| = 3-D length.
  const double s2 = dn * dn + dz * dz;
  const double h2 = off * off * dz * dz / s2;
  return h2 < rho2 ? 2 * std::sqrt((rho2 - h2) / s2) : 0.0;
}
double flat_chord(double off, double dn, double dz, double h) {
  // Slab method on the box |n| <= h, |z| <= h with the ray n = off + dn t, z = dz t
  // (t = 3-D length along the ray).
  double t0 = -h / std::abs(dz), t1 = h / std::abs(dz);
  if (std::abs(dn) > 1e-15) {
    double a = (-h - off) / dn, b = (h - off) / dn;
    if (a > b) std::swap(a, b);
    t0 = std::max(t0, a);
    t1 = std::min(t1, b);
  } else if (std::abs(off) > h) {
    return 0.0;
  }
  return std::max(0.0, t1 - t0);
}

// A ray at up to 70 degrees from the board normal meets a round wire within rho / cos(70)
// = 2.9 rho of its centre line in the plane, a flat one within rho (1 + tan(70)) = 3.75 rho.
double reach_factor(WireProfile p) { return p == WireProfile::Flat ? 4.0 : 3.0; }

struct Scene {
  const Board* b = nullptr;
  std::vector<Rod> rods;
  WireProfile profile = WireProfile::Round;
  double bin = 5.0, x0 = 0, y0 = 0;
  int nx = 0, ny = 0;
  std::vector<std::vector<int>> wires, dots;  // per bin: indices

  void build(const Board& board, WireProfile wire_profile) {
    b = &board;
    profile = wire_profile;
    const double margin_factor = reach_factor(wire_profile);
    double xmin = -board.width_mm / 2, xmax = board.width_mm / 2;
    double ymin = -board.height_mm / 2, ymax = board.height_mm / 2;
    for (const BoardWire& w : board.wires) {
      xmin = std::min({xmin, w.a.x(), w.b.x()});
      xmax = std::max({xmax, w.a.x(), w.b.x()});
      ymin = std::min({ymin, w.a.y(), w.b.y()});
      ymax = std::max({ymax, w.a.y(), w.b.y()});
    }
    x0 = xmin - 5;
    y0 = ymin - 5;
    nx = int((xmax - xmin + 10) / bin) + 1;
    ny = int((ymax - ymin + 10) / bin) + 1;
    wires.assign(size_t(nx) * ny, {});
    dots.assign(size_t(nx) * ny, {});
    for (const BoardWire& w : board.wires) {
      const Eigen::Vector2d e = (w.b - w.a).normalized();
      const double rho = w.width_mm / 2;
      rods.push_back({w.a.x(), w.a.y(), e.x(), e.y(), -e.y(), e.x(), (w.b - w.a).norm(), rho,
                      rho * rho, margin_factor * rho});
    }
    for (size_t i = 0; i < board.wires.size(); ++i) {
      const BoardWire& w = board.wires[i];
      const double reach = margin_factor * w.width_mm / 2;
      const Eigen::Vector2d e = w.b - w.a;
      const double L = e.norm();
      // Walk along the wire, marking every bin within reach.
      const int steps = std::max(1, int(L / (bin / 4)));
      for (int s = 0; s <= steps; ++s) {
        const Eigen::Vector2d p = w.a + e * (double(s) / steps);
        mark(p, reach, int(i), &wires);
      }
    }
    for (size_t i = 0; i < board.dots.size(); ++i) {
      const BoardDot& d = board.dots[i];
      mark(d.centre, d.diameter_mm / 2 + 0.5, int(i), &dots);
    }
  }
  void mark(const Eigen::Vector2d& p, double reach, int i, std::vector<std::vector<int>>* list) {
    const int ia = int((p.x() - reach - x0) / bin), ib = int((p.x() + reach - x0) / bin);
    const int ja = int((p.y() - reach - y0) / bin), jb = int((p.y() + reach - y0) / bin);
    for (int j = std::max(0, ja); j <= std::min(ny - 1, jb); ++j)
      for (int k = std::max(0, ia); k <= std::min(nx - 1, ib); ++k) {
        auto& v = (*list)[size_t(j) * nx + k];
        if (v.empty() || v.back() != i) v.push_back(i);
      }
  }

  // sum(mu * length) along the ray with unit direction d that meets the plane at (x, y).
  double integral(double x, double y, const Eigen::Vector3d& d) const {
    const BoardMaterial& m = b->material;
    const double cz = std::abs(d.z());
    double acc = 0;
    if (std::abs(x) <= b->width_mm / 2 && std::abs(y) <= b->height_mm / 2)
      acc += m.substrate_mu_per_mm * m.substrate_thickness_mm / cz;
    const int k = int((x - x0) / bin), j = int((y - y0) / bin);
    if (k < 0 || j < 0 || k >= nx || j >= ny) return acc;
    const size_t cell = size_t(j) * nx + k;
    for (int i : wires[cell]) {
      const Rod& w = rods[size_t(i)];
      const double qx = x - w.ax, qy = y - w.ay;
      const double along = qx * w.ex + qy * w.ey;
      if (along < 0 || along > w.L) continue;
      const double off = qx * w.nx + qy * w.ny;
      if (std::abs(off) > w.reach) continue;
      const double dn = d.x() * w.nx + d.y() * w.ny;
      acc += m.wire_mu_per_mm * (profile == WireProfile::Flat ? flat_chord(off, dn, d.z(), w.rho)
                                                             : round_chord(off, dn, d.z(), w.rho2));
    }
    for (int i : dots[cell]) {
      const BoardDot& dot = b->dots[size_t(i)];
      const double dx = x - dot.centre.x(), dy = y - dot.centre.y(), r = dot.diameter_mm / 2;
      if (dx * dx + dy * dy < r * r) acc += m.dot_mu_per_mm * m.dot_thickness_mm / cz;
    }
    return acc;
  }
};

// SplitMix64 (Steele, Lea, Flood 2014) as a standard uniform random bit generator: small
// enough to seed afresh for every pixel, so a pixel's noise depends only on the seed, its
// position and its mean (a Poisson draw takes a varying number of random numbers; with one
// stream for the image, a shuttered pixel would shift the noise of every pixel after it).
struct SplitMix64 {
  using result_type = std::uint64_t;
  std::uint64_t state;
  static constexpr result_type min() { return 0; }
  static constexpr result_type max() { return ~result_type(0); }
  result_type operator()() {
    std::uint64_t z = (state += 0x9e3779b97f4a7c15ull);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    return z ^ (z >> 31);
  }
};

// Background clutter in detector pixels: a smooth field (blobs + table) sampled per pixel
// (it varies over >= 20 px) and bars evaluated per supersample (their edges are sharp).
struct Clutter {
  struct Bar {
    double px, py, ex, ey, half_len, radius, peak;
  };
  cv::Mat smooth;  // CV_32F, mu * length per pixel
  std::vector<Bar> bars;

  void build(const XrayOptions& o) {
    const int W = o.width, H = o.height;
    const double A = o.clutter;
    smooth = cv::Mat::zeros(H, W, CV_32F);
    if (A <= 0) return;
    // Own stream, so the clutter does not repeat the noise's draws.
    std::mt19937_64 rng(o.seed ^ 0x9e3779b97f4a7c15ull);
    std::uniform_real_distribution<double> uni(0.0, 1.0);
    cv::Mat blobs = cv::Mat::zeros(H, W, CV_32F);
    for (int k = 0; k < XrayOptions::kClutterBlobs; ++k) {
      const double cx = uni(rng) * W, cy = uni(rng) * H, sg = 20 + 130 * uni(rng);
      const double w = 0.3 + 0.7 * uni(rng), inv2 = 1.0 / (2 * sg * sg);
      const int u0 = std::max(0, int(cx - 4 * sg)), u1 = std::min(W - 1, int(cx + 4 * sg));
      const int v0 = std::max(0, int(cy - 4 * sg)), v1 = std::min(H - 1, int(cy + 4 * sg));
      for (int v = v0; v <= v1; ++v) {
        float* row = blobs.ptr<float>(v);
        for (int u = u0; u <= u1; ++u) {
          const double du = u - cx, dv = v - cy;
          row[u] += float(w * std::exp(-(du * du + dv * dv) * inv2));
        }
      }
    }
    double lo, hi;
    cv::minMaxLoc(blobs, &lo, &hi);
    if (hi > 0) blobs *= A / hi;
    // Table slab: path length linear along a random direction, 0.25 A .. 0.75 A.
    const double th = 2 * kPi * uni(rng);
    const double gx = std::cos(th), gy = std::sin(th);
    const double span = std::abs(gx) * (W - 1) + std::abs(gy) * (H - 1);
    const double base = std::min(0.0, gx * (W - 1)) + std::min(0.0, gy * (H - 1));
    for (int v = 0; v < H; ++v) {
      float* row = smooth.ptr<float>(v);
      const float* b = blobs.ptr<float>(v);
      for (int u = 0; u < W; ++u) {
        const double t = (gx * u + gy * v - base) / span;
        row[u] = float(b[u] + A * (0.25 + 0.5 * t));
      }
    }
    const int n_bars = 2 + int(uni(rng) * 2);
    const double diag = std::hypot(W, H);
    for (int k = 0; k < n_bars; ++k) {
      if (!o.clutter_bars) break;  // same draws before, so the smooth part is unchanged
      const double a = kPi * uni(rng);
      bars.push_back({(0.15 + 0.7 * uni(rng)) * W, (0.15 + 0.7 * uni(rng)) * H, std::cos(a),
                      std::sin(a), 0.5 * diag * (0.6 + 0.4 * uni(rng)), 0.5 * (5 + 10 * uni(rng)),
                      2 * A});
    }
  }
  // Bars' mu * length at a sample: round rods, chord sqrt(1 - (d / r)^2) times the peak.
  double bars_at(double u, double v) const {
    double acc = 0;
    for (const Bar& b : bars) {
      const double qx = u - b.px, qy = v - b.py;
      if (std::abs(qx * b.ex + qy * b.ey) > b.half_len) continue;
      const double d = (qx * -b.ey + qy * b.ex) / b.radius;
      if (d * d < 1) acc += b.peak * std::sqrt(1 - d * d);
    }
    return acc;
  }
};

}  // namespace

double collimator_transmission(const XrayOptions& o, double u, double v) {
  if (o.collimate <= 0 || o.collimate >= 1) return 1.0;
  const double hw = 0.5 * o.collimate * o.width, hh = 0.5 * o.collimate * o.height;
  const double pen = XrayOptions::kCollimatorPenumbraPx;
  // Linear ramp across the penumbra centred on the shutter's edge, per axis.
  const double fu = std::clamp((hw - std::abs(u - 0.5 * (o.width - 1))) / pen + 0.5, 0.0, 1.0);
  const double fv = std::clamp((hh - std::abs(v - 0.5 * (o.height - 1))) / pen + 0.5, 0.0, 1.0);
  const double t = XrayOptions::kCollimatorTransmission;
  return t + (1 - t) * fu * fv;
}

bool in_open_field(const XrayOptions& o, double u, double v, double margin_px) {
  if (o.collimate <= 0 || o.collimate >= 1) return true;
  const double hw = 0.5 * o.collimate * o.width - margin_px;
  const double hh = 0.5 * o.collimate * o.height - margin_px;
  return std::abs(u - 0.5 * (o.width - 1)) <= hw && std::abs(v - 0.5 * (o.height - 1)) <= hh;
}

Intensifier intensifier_for_view(double alpha_deg, double beta_deg, int width, int height) {
  const double sa = std::sin(alpha_deg * kDegToRad);
  const double sb = std::sin(beta_deg * kDegToRad);
  Intensifier d;
  d.enabled = true;
  d.k1 = 0.035 + 0.010 * sa - 0.006 * sb;
  d.k2 = 0.004;
  d.s = 0.012 + 0.015 * sb + 0.008 * sa;
  d.cx = 0.5 * (width - 1) + 3 + 2 * sa;
  d.cy = 0.5 * (height - 1) - 2 + 1.5 * sb;
  d.scale = 0.5 * std::min(width, height);
  d.field_radius = 0.48 * std::min(width, height);
  return d;
}

Intensifier realistic_intensifier_for_view(double alpha_deg, double beta_deg, int width,
                                           int height) {
  Intensifier d = intensifier_for_view(alpha_deg, beta_deg, width, height);
  // The low-order part at 3/4 of the default's, so that one homography leaves about 2 px.
  d.k1 *= kRealisticLowOrder, d.k2 *= kRealisticLowOrder, d.s *= kRealisticLowOrder;
  d.high = high_order_for_view(alpha_deg, beta_deg, width, height);
  return d;
}

namespace {

Eigen::Vector2d low_order_distort(const Intensifier& d, const Eigen::Vector2d& p) {
  const double x = p.x() - d.cx, y = p.y() - d.cy;
  const double t = (x * x + y * y) / (d.scale * d.scale);
  const double f = 1 + d.k1 * t + d.k2 * t * t, th = d.s * t;
  const double c = std::cos(th), sn = std::sin(th);
  return {d.cx + f * (c * x - sn * y), d.cy + f * (sn * x + c * y)};
}

Eigen::Vector2d low_order_undistort(const Intensifier& d, const Eigen::Vector2d& y) {
  // Newton from the first-order inverse 2y - D(y); the Jacobian of D in polar form:
  // radius r -> r f(t), angle + s t, t = r^2 / scale^2.
  Eigen::Vector2d p = 2 * y - low_order_distort(d, y);
  const double S2 = d.scale * d.scale;
  for (int it = 0; it < 30; ++it) {
    const Eigen::Vector2d e = low_order_distort(d, p) - y;
    if (e.norm() < 1e-12 * d.scale) break;
    const double x = p.x() - d.cx, yy = p.y() - d.cy, t = (x * x + yy * yy) / S2;
    const double f = 1 + d.k1 * t + d.k2 * t * t, fp = d.k1 + 2 * d.k2 * t, th = d.s * t;
    const double c = std::cos(th), sn = std::sin(th);
    Eigen::Matrix2d R, J;
    R << c, -sn, sn, c;
    const Eigen::Vector2d v(x, yy), Rv = R * v, RJv = R * Eigen::Vector2d(-yy, x);
    J = f * R + (fp * Rv + f * d.s * RJv) * (2.0 / S2) * v.transpose();
    p -= J.inverse() * e;
  }
  return p;
}

}  // namespace

Eigen::Vector2d intensifier_distort(const Intensifier& d, const Eigen::Vector2d& p) {
  const Eigen::Vector2d y = low_order_distort(d, p);
  return d.high.enabled ? Eigen::Vector2d(y + high_order_displacement(d.high, y)) : y;
}

Eigen::Vector2d intensifier_undistort(const Intensifier& d, const Eigen::Vector2d& z) {
  Eigen::Vector2d y = z;
  if (d.high.enabled) {
    // y + delta(y) = z by Newton (delta moves points by a few px, its slope is ~1e-2).
    for (int it = 0; it < 30; ++it) {
      const Eigen::Vector2d e = y + high_order_displacement(d.high, y) - z;
      if (e.norm() < 1e-12 * d.scale) break;
      y -= (Eigen::Matrix2d::Identity() + high_order_jacobian(d.high, y)).inverse() * e;
    }
  }
  return low_order_undistort(d, y);
}

double intensifier_field_gain(const Intensifier& d, int width, int height, double u, double v) {
  const double r = std::hypot(u - 0.5 * (width - 1), v - 0.5 * (height - 1));
  const double f = std::clamp((d.field_radius - r) / 1.5 + 0.5, 0.0, 1.0);
  return Intensifier::kDark + (1 - Intensifier::kDark) * f;
}

double xray_line_integral(const Board& board, const Mat34& P_in, double u, double v,
                          WireProfile profile) {
  Scene sc;
  sc.build(board, profile);
  Camera cam;
  cam.set(normalise_sign(P_in));
  double x, y;
  Eigen::Vector3d d;
  return cam.hit(u, v, &x, &y, &d) ? sc.integral(x, y, d) : 0.0;
}

cv::Mat render_xray(const Board& board, const Mat34& P_in, const XrayOptions& opt) {
  opt.validate();
  Camera cam;
  cam.set(normalise_sign(P_in));
  Scene sc;
  sc.build(board, opt.wire_profile);
  return detail::render_line_integrals(
      [&](double u, double v) {
        double x, y;
        Eigen::Vector3d d;
        return cam.hit(u, v, &x, &y, &d) ? sc.integral(x, y, d) : 0.0;
      },
      opt);
}

namespace detail {

Mat34 normalise_sign(const Mat34& P) {
  return P.leftCols<3>().determinant() < 0 ? Mat34(-P) : P;
}

cv::Mat render_line_integrals(const LineIntegral& line_integral, const XrayOptions& opt) {
  opt.validate();
  const int W = opt.width, H = opt.height, S = opt.supersample;
  cv::Mat intensity(H, W, CV_32F);
  const double inv = 1.0 / (S * S);
  const Intensifier& ii = opt.intensifier;
  Clutter clutter;
  clutter.build(opt);
  const bool has_clutter = opt.clutter > 0;
  const bool has_collimator = opt.collimate > 0 && opt.collimate < 1;
  // Rows in parallel: each pixel depends only on the geometry, so the result is the same
  // for any thread count (the noise is drawn afterwards, in order).
  cv::parallel_for_(cv::Range(0, H), [&](const cv::Range& rows) {
    for (int v = rows.start; v < rows.end; ++v) {
      float* row = intensity.ptr<float>(v);
      for (int u = 0; u < W; ++u) {
        double sum = 0;
        for (int a = 0; a < S; ++a)
          for (int c = 0; c < S; ++c) {
            const double uu = u - 0.5 + (c + 0.5) / S, vv = v - 0.5 + (a + 0.5) / S;
            sum += sample_through_intensifier(
                ii, W, H, uu, vv,
                [&](const Eigen::Vector2d& p) { return line_integral(p.x(), p.y()); });
          }
        double q = sum * inv;
        if (has_clutter) {
          // Smooth part per pixel, bars per sample (their edges are sharp).
          double bars = 0;
          for (int a = 0; a < S; ++a)
            for (int c = 0; c < S; ++c)
              bars += std::exp(-clutter.bars_at(u - 0.5 + (c + 0.5) / S, v - 0.5 + (a + 0.5) / S));
          q *= std::exp(-double(clutter.smooth.at<float>(v, u))) * bars * inv;
        }
        if (has_collimator) q *= collimator_transmission(opt, u, v);
        row[u] = float(q);
      }
    }
  });
  return expose_and_quantise(intensity, opt);
}

}  // namespace detail

cv::Mat expose_and_quantise(cv::Mat intensity, const XrayOptions& opt) {
  const int W = intensity.cols, H = intensity.rows;
  const double sigma = std::hypot(opt.focal_blur_px, opt.detector_blur_px);
  if (sigma > 0.05)
    cv::GaussianBlur(intensity, intensity, cv::Size(0, 0), sigma, sigma, cv::BORDER_REPLICATE);
  const double top = double((1 << opt.bits) - 1), scale = opt.full_scale * top;
  cv::Mat out(H, W, opt.bits == 8 ? CV_8U : CV_16U);
  for (int v = 0; v < H; ++v) {
    const float* in = intensity.ptr<float>(v);
    for (int u = 0; u < W; ++u) {
      double q = in[u];
      // Quanta counted by the detector after the blur (the detector's blur spreads the
      // signal, the counting is per pixel): Poisson of mean N q.
      const double n = opt.photons * q;
      if (opt.photons > 0 && n > 0) {
        SplitMix64 rng{opt.seed * 0xd1b54a32d192ed03ull + std::uint64_t(v) * W + u};
        rng();  // one step mixes the seed and position into the state
        // A fresh distribution too: libstdc++'s keeps a cached normal deviate between calls.
        std::poisson_distribution<long long> quanta(n);
        q = double(quanta(rng)) / opt.photons;
      }
      double val = std::clamp(std::round(q * scale), 0.0, top);
      if (opt.invert) val = top - val;
      if (opt.bits == 8)
        out.at<std::uint8_t>(v, u) = std::uint8_t(val);
      else
        out.at<std::uint16_t>(v, u) = std::uint16_t(val);
    }
  }
  return out;
}


}  // namespace carm::fit
