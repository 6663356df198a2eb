// lean_eigen_eval (lean_eigen.hpp), compiled once per optimisation level: CMakeLists.txt
// defines CARM_BENCH_LEAN_NS (carm_bench_lean_o2 or _o3) and the flag.
#include "lean_eigen.hpp"

#include <cmath>

#ifndef CARM_BENCH_LEAN_NS
#error "CARM_BENCH_LEAN_NS must name the namespace of this copy (bench/runtime/CMakeLists.txt)"
#endif

namespace CARM_BENCH_LEAN_NS {

namespace {

using carm::fit::Mat3;
using carm::fit::Mat4;
using carm::fit::Vec3;

constexpr double kDegToRad = 3.14159265358979323846 / 180.0;

double lean_poly(const double* c, int degree, double x, double y) {
  double xp[7] = {1.0}, yp[7] = {1.0};  // powers x^i, y^i; degree <= 6 (blob format)
  for (int i = 1; i <= degree; ++i) {
    xp[i] = xp[i - 1] * x;
    yp[i] = yp[i - 1] * y;
  }
  double s = 0.0;
  for (int n = 0, j = 0; n <= degree; ++n)
    for (int m = 0; m <= n; ++m, ++j) s += c[j] * xp[n - m] * yp[m];
  return s;
}

}  // namespace

// The polynomials use the same parameters for both coordinates; reference models
// (MODEL.md (24)) share alpha_c/s, beta_c/s.
__attribute__((noinline)) void lean_eigen_eval(const carm_bench::LeanModel& m, double alpha,
                                               double beta, double sid, carm::fit::Pose* out) {
  Mat4 Ea = Mat4::Identity();
  const Mat3 Ra = Eigen::AngleAxisd(alpha * kDegToRad, m.a).toRotationMatrix();
  Ea.topLeftCorner<3, 3>() = Ra;
  Ea.topRightCorner<3, 1>() = m.p - Ra * m.p;
  const double b = beta * kDegToRad, cb = std::cos(b), sb = std::sin(b);
  Mat4 Eb = Mat4::Identity();
  Eb(1, 1) = cb;
  Eb(1, 2) = -sb;
  Eb(2, 1) = sb;
  Eb(2, 2) = cb;
  Eb(1, 3) = m.r * sb;
  Eb(2, 3) = m.r - m.r * cb;
  const Mat4 T = m.E0 * Ea * Eb * m.Eac;
  out->R = T.topLeftCorner<3, 3>().transpose();
  out->t = -out->R * T.topRightCorner<3, 1>();
  const double f = m.k * (sid + m.delta);
  const double x = (alpha - m.ac) * m.inv_as, y = (beta - m.bc) * m.inv_bs;
  const double u0 = lean_poly(m.cu, m.deg_u, x, y), v0 = lean_poly(m.cv, m.deg_v, x, y);
  out->K << f, 0, u0, 0, f, v0, 0, 0, 1;
  out->P.leftCols<3>() = out->K * out->R;
  out->P.col(3) = out->K * out->t;
  out->source_w = T.topRightCorner<3, 1>();
  const double z = f * m.pitch;
  const Vec3 centre_cam((m.uc - u0) / f * z, (m.vc - v0) / f * z, z);
  out->detector_centre_w = T.topLeftCorner<3, 3>() * centre_cam + out->source_w;
  out->flags = (alpha < m.amin || alpha > m.amax || beta < m.bmin || beta > m.bmax ||
                sid < m.smin || sid > m.smax)
                   ? carm::fit::kOutsideDomain
                   : 0u;
}

}  // namespace CARM_BENCH_LEAN_NS
