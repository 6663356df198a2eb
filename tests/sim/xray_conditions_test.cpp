// The X-ray renderer's physics against truth it did not produce: the flat and round wires'
// line integrals against a 3-D ray-box / ray-cylinder intersection written here, the wire
// width measured on a rendered image (slanted-wire method) against the width predicted from
// diameter, magnification and pixel pitch, and the noise against Poisson statistics.

#include <gtest/gtest.h>

#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <map>
#include <vector>

#include "board/board.hpp"
#include "sim/sim.hpp"
#include "xray_sim/xray_sim.hpp"

namespace carm::fit {
namespace {

Eigen::Vector3d source_of(const Mat34& P) {
  return -P.leftCols<3>().inverse() * P.col(3);
}

Eigen::Vector2d project(const Mat34& P, const Eigen::Vector3d& X) {
  const Eigen::Vector3d h = P * X.homogeneous();
  return h.hnormalized();
}

// Length inside the box |X[across] - c| <= h, |Z| <= h (unbounded along the wire) of the
// line through C and X0 (3-D slab method in world coordinates).
double box_chord(const Eigen::Vector3d& C, const Eigen::Vector3d& X0, int across, double c,
                 double h) {
  const Eigen::Vector3d d = (X0 - C).normalized();
  double t0 = -1e300, t1 = 1e300;
  auto slab = [&](double origin, double dir, double lo, double hi) {
    if (std::abs(dir) < 1e-15) {
      if (origin < lo || origin > hi) t0 = 1, t1 = 0;
      return;
    }
    double a = (lo - origin) / dir, b = (hi - origin) / dir;
    if (a > b) std::swap(a, b);
    t0 = std::max(t0, a);
    t1 = std::min(t1, b);
  };
  slab(C[across], d[across], c - h, c + h);
  slab(C.z(), d.z(), -h, h);
  return std::max(0.0, t1 - t0);
}

// Length inside the cylinder (X[across] - c)^2 + Z^2 <= r^2 of the same line.
double cylinder_chord(const Eigen::Vector3d& C, const Eigen::Vector3d& X0, int across, double c,
                      double r) {
  const Eigen::Vector3d d = (X0 - C).normalized();
  const double px = C[across] - c, pz = C.z(), dx = d[across], dz = d.z();
  const double a = dx * dx + dz * dz, b = 2 * (px * dx + pz * dz), q = px * px + pz * pz - r * r;
  const double disc = b * b - 4 * a * q;
  return disc > 0 ? std::sqrt(disc) / a : 0.0;
}

// The substrate's contribution along the same line (a slab of the board's thickness).
double substrate(const Board& b, const Eigen::Vector3d& C, const Eigen::Vector3d& X0) {
  const Eigen::Vector3d d = (X0 - C).normalized();
  return b.material.substrate_mu_per_mm * b.material.substrate_thickness_mm / std::abs(d.z());
}

// Rays through points next to the middle of a wire (half a pitch from any crossing, away
// from the cell-centre dots), from the simulated C-arm's views, frontal and oblique.
TEST(XrayConditions, WireLineIntegralsEqualAnalyticChords) {
  const Board b = default_board();
  const SimCarm carm = default_carm();
  const double D = b.wires.front().width_mm, h = D / 2, mu = b.material.wire_mu_per_mm;
  // Offsets from the wire's centre line in the board plane, in units of h: inside, at the
  // edge, outside a frontal ray's shadow but inside an oblique one's, and well outside.
  const double offsets[] = {0.0, 0.3, -0.75, 0.98, 1.2, -1.6, 2.4, 5.0};
  int hits = 0, misses = 0;
  for (const Orientation& o : std::vector<Orientation>{{0, 0}, {30, -45}, {-30, 30}, {20, 10}}) {
    const Mat34 P = carm.P(o.alpha_deg, o.beta_deg, 1000);
    const Eigen::Vector3d C = source_of(P);
    // A wire along Y at X = -50 and one along X at Y = 40, met half a pitch from a crossing.
    for (int across = 0; across < 2; ++across)
      for (double off : offsets) {
        const double centre = across == 0 ? -50.0 : 40.0;
        Eigen::Vector3d X0(0, 0, 0);
        X0[across] = centre + off * h;
        X0[1 - across] = 15.0;
        const Eigen::Vector2d uv = project(P, X0);
        const double base = substrate(b, C, X0);
        const double flat = xray_line_integral(b, P, uv.x(), uv.y(), WireProfile::Flat);
        const double round = xray_line_integral(b, P, uv.x(), uv.y(), WireProfile::Round);
        const double box = box_chord(C, X0, across, centre, h);
        const double cyl = cylinder_chord(C, X0, across, centre, h);
        EXPECT_NEAR(flat - base, mu * box, 1e-9) << o.alpha_deg << ":" << o.beta_deg << " off " << off;
        EXPECT_NEAR(round - base, mu * cyl, 1e-9) << o.alpha_deg << ":" << o.beta_deg << " off " << off;
        (box > 0 ? hits : misses) += 1;
      }
  }
  // The offsets reach both sides of the shadow's edge.
  EXPECT_GT(hits, 20);
  EXPECT_GT(misses, 8);
  // A frontal ray through the flat wire's interior crosses its full height D.
  const Mat34 P0 = carm.P(0, 0, 1000);
  const Eigen::Vector3d C0 = source_of(P0);
  EXPECT_NEAR(box_chord(C0, Eigen::Vector3d(-50, 15, 0), 0, -50, h), D, 0.01 * D);
}

// FWHM of samples (x ascending, y): linear interpolation at half the maximum.
double fwhm_of(const std::vector<double>& x, const std::vector<double>& y) {
  const double half = *std::max_element(y.begin(), y.end()) / 2;
  size_t a = 0, z = y.size() - 1;
  while (y[a] < half) ++a;
  while (y[z] < half) --z;
  const double left = x[a - 1] + (half - y[a - 1]) / (y[a] - y[a - 1]) * (x[a] - x[a - 1]);
  const double right = x[z] + (half - y[z]) / (y[z + 1] - y[z]) * (x[z + 1] - x[z]);
  return right - left;
}

// The predicted contrast profile across a wire of projected width w px and the FWHM it
// gives. The wire's chord profile goes through Beer-Lambert and is integrated over each
// pixel (a box of 1 px). The blur then acts either continuously (`on_grid` false) or, as
// the renderer documents, on the pixel grid: a sampled Gaussian applied to the pixel
// values, for every phase of the grid against the wire (0.01 px steps).
double predicted_fwhm(WireProfile profile, double w, double mu_D, double sigma, bool on_grid) {
  auto contrast = [&](double x) {
    const double r = 2 * x / w;
    if (std::abs(r) >= 1) return 0.0;
    return 1 - std::exp(-mu_D * (profile == WireProfile::Flat ? 1 : std::sqrt(1 - r * r)));
  };
  // Pixel values tabulated at 0.01 px steps (the sample positions and the kernel's taps
  // are multiples of it).
  const int reach = int(std::ceil(5 * sigma)) + 1;
  const int half_span = int(std::ceil(w / 2 + 3 * sigma)) + 2, n0 = (half_span + reach) * 100;
  std::vector<double> pixel(2 * n0 + 1);
  for (int i = -n0; i <= n0; ++i) {
    double s = 0;  // mean over [x - 0.5, x + 0.5]
    for (int k = 0; k < 500; ++k) s += contrast(i / 100.0 - 0.5 + (k + 0.5) / 500);
    pixel[size_t(i + n0)] = s / 500;
  }
  // Grid: the kernel's samples at whole pixels around x. Continuous: every 0.02 px.
  const int step = on_grid ? 100 : 2;
  std::vector<double> x, y;
  for (int i = -half_span * 100; i <= half_span * 100; ++i) {
    double s = 0, ws = 0;
    for (int t = -reach * 100; t <= reach * 100; t += step) {
      const double g = std::exp(-0.5 * (t / 100.0) * (t / 100.0) / (sigma * sigma));
      s += g * pixel[size_t(i - t + n0)];
      ws += g;
    }
    x.push_back(i / 100.0);
    y.push_back(s / ws);
  }
  return fwhm_of(x, y);
}

// A single wire (no crossings, no dots) seen frontally through its own camera: projected
// width w = f D / Z px with f = SID / pitch. Measured by the slanted-wire method: the wire
// runs 2.5 degrees off the columns, so the pixel centres sample every sub-pixel phase;
// the samples binned at 0.05 px across the wire give the profile, then its FWHM.
double measured_fwhm(WireProfile profile, double pitch_mm, double D, double sigma) {
  Board b;
  b.width_mm = b.height_mm = 600;
  b.material.substrate_thickness_mm = 1.6;
  const double tilt = 2.5 * 3.14159265358979323846 / 180;
  BoardWire wire;
  wire.a = {0.07 - 100 * std::sin(tilt), -100 * std::cos(tilt)};
  wire.b = {0.07 + 100 * std::sin(tilt), 100 * std::cos(tilt)};
  wire.width_mm = D;
  b.wires = {wire};
  const int W = 256, H = 512;
  const double sid = 1000, Z = 725, f = sid / pitch_mm, u0 = 0.5 * (W - 1), v0 = 0.5 * (H - 1);
  Mat34 P;
  P << f, 0, u0, u0 * Z, 0, f, v0, v0 * Z, 0, 0, 1, Z;  // K [I | (0, 0, Z)]
  XrayOptions o;
  o.width = W;
  o.height = H;
  o.supersample = 16;
  o.photons = 0;
  o.focal_blur_px = 0;
  o.detector_blur_px = sigma;
  o.bits = 16;
  o.wire_profile = profile;
  const cv::Mat img = render_xray(b, P, o);
  // Background from the columns far from the wire; the wire's line in the image.
  double bg = 0;
  int nbg = 0;
  for (int v = 40; v < H - 40; ++v)
    for (int u : {5, 6, W - 7, W - 6}) bg += img.at<std::uint16_t>(v, u), ++nbg;
  bg /= nbg;
  const Eigen::Vector2d pa = project(P, Eigen::Vector3d(wire.a.x(), wire.a.y(), 0));
  const Eigen::Vector2d pb = project(P, Eigen::Vector3d(wire.b.x(), wire.b.y(), 0));
  const Eigen::Vector2d e = (pb - pa).normalized(), n(-e.y(), e.x());
  constexpr double kBin = 0.1;
  std::map<int, std::pair<double, int>> bins;
  for (int v = 40; v < H - 40; ++v)
    for (int u = 0; u < W; ++u) {
      const double across = (Eigen::Vector2d(u, v) - pa).dot(n);
      if (std::abs(across) > 12) continue;
      auto& bin = bins[int(std::floor(across / kBin))];
      bin.first += 1 - img.at<std::uint16_t>(v, u) / bg;
      bin.second += 1;
    }
  std::vector<double> x, c;
  for (const auto& [k, s] : bins) x.push_back((k + 0.5) * kBin), c.push_back(s.first / s.second);
  return fwhm_of(x, c);
}

// Tolerance 0.03 px: the measurement's bins (0.1 px) and its linear interpolation at half
// maximum (<= 0.01 px each side on these slopes), the 16 x 16 supersampling instead of the
// exact pixel box (averaged out over the phases but for a few thousandths), and the wire's
// depth extent (its near face projects D / Z = 0.14 % larger than its far face). The
// continuous-blur prediction is printed beside it: blurring on the pixel grid widens a 2 px
// wire by 0.07 px at sigma 1.5 px, less than 0.01 px at sigma 0.8 and widths >= 4 px.
TEST(XrayConditions, MeasuredWireWidthMatchesDiameterMagnificationAndPitch) {
  const double mu = Board().material.wire_mu_per_mm;
  struct Case {
    WireProfile profile;
    double pitch, D, sigma;
  };
  for (const Case& k : {Case{WireProfile::Flat, 0.3, 1.0, 0.8}, Case{WireProfile::Round, 0.3, 1.0, 0.8},
                        Case{WireProfile::Flat, 0.15, 1.0, 1.5}, Case{WireProfile::Round, 0.4, 0.6, 0.8},
                        Case{WireProfile::Flat, 0.4, 0.6, 1.5}}) {
    const double w = k.D * (1000 / k.pitch) / 725;  // f D / Z
    const double want = predicted_fwhm(k.profile, w, mu * k.D, k.sigma, true);
    const double continuous = predicted_fwhm(k.profile, w, mu * k.D, k.sigma, false);
    const double got = measured_fwhm(k.profile, k.pitch, k.D, k.sigma);
    const char* name = k.profile == WireProfile::Flat ? "flat" : "round";
    std::printf("%s D %.2f mm pitch %.2f mm sigma %.1f: projected width %.3f px, FWHM predicted "
                "%.3f px (continuous blur %.3f px), measured %.3f px\n",
                name, k.D, k.pitch, k.sigma, w, want, continuous, got);
    EXPECT_NEAR(got, want, 0.03) << name << " pitch " << k.pitch;
  }
}

// A uniform field (a board without wires or dots): the counts must be Poisson: integer,
// mean N T, variance N T, skewness 1 / sqrt(N T) (the Gaussian approximation has none).
TEST(XrayConditions, NoiseIsPoissonInQuanta) {
  Board b;
  b.width_mm = b.height_mm = 2000;
  const int W = 512, H = 512;
  const double Z = 725, f = 2500;
  Mat34 P;
  P << f, 0, 255.5, 255.5 * Z, 0, f, 255.5, 255.5 * Z, 0, 0, 1, Z;
  for (double N : {300.0, 3000.0}) {
    XrayOptions o;
    o.width = W;
    o.height = H;
    o.supersample = 1;
    o.photons = N;
    o.bits = 16;
    o.full_scale = 0.5;  // no clipping: the top is 2 N quanta
    o.seed = 7;
    const cv::Mat img = render_xray(b, P, o);
    const double scale = o.full_scale * 65535, T_axis = std::exp(-0.04 * 1.6);
    double s1 = 0, s2 = 0, s3 = 0, off_integer = 0;
    std::vector<double> counts;
    for (int v = 0; v < H; ++v)
      for (int u = 0; u < W; ++u) {
        const double c = img.at<std::uint16_t>(v, u) / scale * N;  // quanta
        off_integer = std::max(off_integer, std::abs(c - std::round(c)));
        counts.push_back(c);
      }
    // The substrate's path grows away from the axis (1 / cos); use each pixel's own mean.
    double n_px = 0;
    for (int v = 0; v < H; ++v)
      for (int u = 0; u < W; ++u) {
        const double r2 = (std::pow(u - 255.5, 2) + std::pow(v - 255.5, 2)) / (f * f);
        const double mean = N * std::exp(-0.04 * 1.6 * std::sqrt(1 + r2));
        const double d = counts[size_t(v) * W + u] - mean;
        s1 += d / std::sqrt(mean), s2 += d * d / mean, s3 += d * d * d / std::pow(mean, 1.5);
        n_px += 1;
      }
    const double z_mean = s1 / n_px, var = s2 / n_px, skew = s3 / n_px;
    // Each pixel's draw is seeded by its position: neighbours must still be independent.
    double cov = 0, ncov = 0;
    for (int v = 0; v < H; ++v)
      for (int u = 0; u + 1 < W; ++u) {
        const double a = counts[size_t(v) * W + u], b = counts[size_t(v) * W + u + 1];
        cov += (a - N * T_axis) * (b - N * T_axis), ncov += 1;
      }
    const double neighbour_corr = cov / ncov / (N * T_axis);
    const double lam = N * T_axis;
    std::printf("N %.0f: quanta off integers by <= %.3g, standardised mean %.4f, variance / mean "
                "%.4f, skewness %.4f (Poisson 1/sqrt(%.0f) = %.4f), neighbour correlation %.4f\n",
                N, off_integer, z_mean, var, skew, lam, 1 / std::sqrt(lam), neighbour_corr);
    // 16 bits: one quantum is >= 10.9 DN, so a Poisson count is stored within half a DN of
    // an integer number of quanta (a Gaussian draw would be off by up to half a quantum).
    EXPECT_LE(off_integer, 0.5 / (scale / N) + 1e-9);
    // Standard errors over 262144 pixels: mean 0.002, variance 0.0028, skewness 0.0048.
    EXPECT_NEAR(z_mean, 0, 0.01);
    EXPECT_NEAR(var, 1, 0.015);
    EXPECT_NEAR(skew, 1 / std::sqrt(lam), 0.025);
    EXPECT_NEAR(neighbour_corr, 0, 0.012);  // 5 standard errors, and the substrate's slow drift
  }
}

// 12-bit output, the format: the quantisation adds 1/12 DN^2, nothing else.
TEST(XrayConditions, TwelveBitNoiseStaysPoisson) {
  Board b;
  b.width_mm = b.height_mm = 2000;
  b.material.substrate_mu_per_mm = 0;
  Mat34 P;
  P << 2500, 0, 255.5, 255.5 * 725, 0, 2500, 255.5, 255.5 * 725, 0, 0, 1, 725;
  XrayOptions o;
  o.width = o.height = 512;
  o.supersample = 1;
  o.photons = 3000;
  o.bits = 12;
  const cv::Mat img = render_xray(b, P, o);
  cv::Scalar mean, sd;
  cv::meanStdDev(img, mean, sd);
  const double dn_per_quantum = o.full_scale * 4095 / o.photons;
  const double expect_sd = std::sqrt(o.photons * dn_per_quantum * dn_per_quantum + 1.0 / 12);
  EXPECT_NEAR(mean[0], o.full_scale * 4095, 0.7);  // 5 standard errors (67 DN / 512)
  EXPECT_NEAR(sd[0], expect_sd, 0.015 * expect_sd);
}

}  // namespace
}  // namespace carm::fit
