#include "synth.hpp"

#include <algorithm>
#include <cmath>
#include <random>

namespace carm::fit::test {

namespace {
constexpr double kDeg = 3.14159265358979323846 / 180.0;

Mat3 rot(const Vec3& axis, double deg) {
  return Eigen::AngleAxisd(deg * kDeg, axis.normalized()).toRotationMatrix();
}

std::map<int, Vec3> board() {
  std::map<int, Vec3> b;
  for (int row = 0; row < 27; ++row)
    for (int col = 0; col < 27; ++col)
      b[27 * row + col] = Vec3(10.0 * (col - 13), 10.0 * (row - 13), 0);
  return b;
}
}  // namespace

SynthCarm make_carm(std::uint64_t seed, bool roll90, bool negative_alpha) {
  std::mt19937_64 gen(seed);
  auto uni = [&](double lo, double hi) {
    return lo + (hi - lo) * (double(gen() >> 11) * (1.0 / 9007199254740992.0));
  };
  SynthCarm c;
  Kinematics& k = c.kin;
  k.r = uni(760, 840);
  // The board lies on the table, turned in its plane and slightly tilted; the source is
  // below it (cam z points up through the board).
  k.E0_R = rot(Vec3::UnitZ(), uni(-30, 30)) * rot(Vec3::UnitX(), uni(-3, 3)) *
           rot(Vec3::UnitY(), uni(-3, 3));
  const Vec3 O_w(uni(-15, 15), uni(-15, 15), uni(-30, 30));  // circle centre near the board
  k.E0_t = O_w - k.E0_R * Vec3(0, 0, k.r);
  k.a = Vec3(uni(-0.04, 0.04), 1.0, uni(-0.04, 0.04)).normalized();
  if (negative_alpha) k.a = -k.a;
  k.p = Vec3(uni(-10, 10), 0.0, k.r + uni(-20, 20));
  k.Eac = rot(Vec3::UnitZ(), (roll90 ? 90.0 : 0.0) + uni(-3, 3)) * rot(Vec3::UnitX(), uni(-2, 2)) *
          rot(Vec3::UnitY(), uni(-2, 2));
  c.f_px = 3000.0 + uni(-50, 50);
  c.pp = Eigen::Vector2d(511.5 + uni(-10, 10), 511.5 + uni(-10, 10));
  return c;
}

Grid paper_grid() {
  Grid g;
  for (double a : {-30, -20, -10, 0, 10, 20, 30})
    for (double b : {-45, -30, -20, -10, 0, 10, 20, 30}) g.emplace_back(a, b);
  return g;
}

std::map<int, Vec3> bead_volume() {
  std::map<int, Vec3> b;
  for (int k = 0; k < 4; ++k)
    for (int row = 0; row < 6; ++row)
      for (int col = 0; col < 6; ++col)
        b[36 * k + 6 * row + col] = Vec3(25.0 * (col - 2.5), 25.0 * (row - 2.5), 25.0 * (k - 1.5));
  return b;
}

Dataset synth_dataset(const SynthCarm& c, const Grid& grid, double sid_mm, double noise_px,
                      std::uint64_t seed, const std::map<int, Vec3>& phantom) {
  std::mt19937_64 gen(seed);
  std::normal_distribution<double> n01(0.0, 1.0);
  Dataset d;
  d.width = c.width;
  d.height = c.height;
  d.pixel_spacing_mm = c.pixel_spacing_mm;
  d.phantom = phantom.empty() ? board() : phantom;
  for (const auto& [alpha, beta] : grid) {
    const Mat4 T = T_w_cam(c.kin, alpha, beta);
    const Mat3 R = T.topLeftCorner<3, 3>().transpose();
    const Vec3 t = -R * T.topRightCorner<3, 1>();
    const double u0 =
        c.pp.x() + c.pp_wobble_px * std::sin(alpha * kDeg * 2.0) * std::cos(beta * kDeg);
    const double v0 = c.pp.y() + c.pp_wobble_px * std::sin(beta * kDeg * 1.5);
    DatasetView v;
    v.alpha_deg = alpha;
    v.beta_deg = beta;
    v.sid_mm = sid_mm;
    for (const auto& [id, X] : d.phantom) {
      const Vec3 Xc = R * X + t;
      if (Xc.z() <= 0) continue;
      const double u = c.f_px * Xc.x() / Xc.z() + u0 + noise_px * n01(gen);
      const double vv = c.f_px * Xc.y() / Xc.z() + v0 + noise_px * n01(gen);
      if (u < 0 || vv < 0 || u > c.width - 1 || vv > c.height - 1) continue;
      v.points.push_back({id, u, vv});
    }
    d.views.push_back(v);
  }
  return d;
}

Dataset synth_plate_series(double k, double delta_mm, double gap_mm,
                           const std::vector<double>& sids, double noise_px, std::uint64_t seed) {
  std::mt19937_64 gen(seed);
  std::normal_distribution<double> n01(0.0, 1.0);
  Dataset d;
  d.width = d.height = 1024;
  d.pixel_spacing_mm = 1.0 / k;
  d.phantom = board();
  const double th = 7.0 * kDeg, t1 = 4.0, t2 = -6.0, u0 = 509.0, v0 = 516.0;
  for (double sid : sids) {
    const double f = k * (sid + delta_mm), depth = sid + delta_mm - gap_mm;
    DatasetView v;
    v.sid_mm = sid;
    v.setup = Setup::PlateOnDetector;
    for (const auto& [id, X] : d.phantom) {
      const double x = std::cos(th) * X.x() - std::sin(th) * X.y() + t1;
      const double y = std::sin(th) * X.x() + std::cos(th) * X.y() + t2;
      const double u = f * x / depth + u0 + noise_px * n01(gen);
      const double vv = f * y / depth + v0 + noise_px * n01(gen);
      if (u < 0 || vv < 0 || u > d.width - 1 || vv > d.height - 1) continue;
      v.points.push_back({id, u, vv});
    }
    d.views.push_back(v);
  }
  return d;
}

double angle_deg(const Mat3& A, const Mat3& B) {
  return Eigen::AngleAxisd(A.transpose() * B).angle() / kDeg;
}

double angle_deg(const Vec3& a, const Vec3& b) {
  return std::acos(std::clamp(a.normalized().dot(b.normalized()), -1.0, 1.0)) / kDeg;
}

}  // namespace carm::fit::test
