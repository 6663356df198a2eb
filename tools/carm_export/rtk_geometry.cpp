#include "carm_export/rtk_geometry.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <sstream>

#include "geometry/geometry.hpp"  // kRadToDeg

namespace carm::exporter {

namespace {

using carm::fit::kRadToDeg;
// |skew| / f and |fx / fy - 1| above this are not rounding: the view has them.
constexpr double kIntrinsicsTol = 1e-12;
// Euler angles recomputed into a rotation must give the rotation back to this.
constexpr double kRotationTol = 1e-12;

double dot(const double a[3], const double b[3]) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }

// RTK's rotation (itk::Euler3DTransform, ZXY order): Rz(z) Rx(x) Ry(y).
void euler_zxy(double x, double y, double z, double m[3][3]) {
  const double cx = std::cos(x), sx = std::sin(x), cy = std::cos(y), sy = std::sin(y),
               cz = std::cos(z), sz = std::sin(z);
  const double rx_ry[3][3] = {{cy, 0, sy}, {sx * sy, cx, -sx * cy}, {-cx * sy, sx, cx * cy}};
  const double rz[3][3] = {{cz, -sz, 0}, {sz, cz, 0}, {0, 0, 1}};
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      m[i][j] = rz[i][0] * rx_ry[0][j] + rz[i][1] * rx_ry[1][j] + rz[i][2] * rx_ry[2][j];
}

}  // namespace

SquarePixelCamera nearest_square_pixel_camera(const double K[3][3], int width, int height) {
  // Normalised coordinates y = K^-1 x of a pixel x (K upper triangular, K[2] = (0, 0, 1)).
  const double fx = K[0][0], s = K[0][1], u0 = K[0][2], fy = K[1][1], v0 = K[1][2];
  auto normalised = [&](double u, double v) {
    const double y2 = (v - v0) / fy;
    return Eigen::Vector2d((u - u0 - s * y2) / fx, y2);
  };
  // The move of x under K' = (f, u0', v0') is (f y1 + u0' - u, f y2 + v0' - v): linear in
  // (f, u0', v0'), so the least-squares K' is one 3 x 3 solve.
  constexpr int kLattice = 17;
  Eigen::Matrix3d A = Eigen::Matrix3d::Zero();
  Eigen::Vector3d b = Eigen::Vector3d::Zero();
  for (int i = 0; i < kLattice; ++i)
    for (int j = 0; j < kLattice; ++j) {
      const double u = (width - 1) * i / double(kLattice - 1);
      const double v = (height - 1) * j / double(kLattice - 1);
      const Eigen::Vector2d y = normalised(u, v);
      const Eigen::Vector3d ru(y.x(), 1, 0), rv(y.y(), 0, 1);
      A += ru * ru.transpose() + rv * rv.transpose();
      b += ru * u + rv * v;
    }
  const Eigen::Vector3d x = A.ldlt().solve(b);
  SquarePixelCamera c;
  c.K[0][0] = c.K[1][1] = x[0];
  c.K[0][2] = x[1];
  c.K[1][2] = x[2];
  c.K[2][2] = 1;
  auto move = [&](double u, double v) {
    const Eigen::Vector2d y = normalised(u, v);
    return std::hypot(x[0] * y.x() + x[1] - u, x[0] * y.y() + x[2] - v);
  };
  double ss = 0;
  for (int i = 0; i < kLattice; ++i)
    for (int j = 0; j < kLattice; ++j) {
      const double m =
          move((width - 1) * i / double(kLattice - 1), (height - 1) * j / double(kLattice - 1));
      ss += m * m;
    }
  c.rms_move_px = std::sqrt(ss / (kLattice * kLattice));
  for (double u : {0.0, width - 1.0})
    for (double v : {0.0, height - 1.0}) c.max_move_px = std::max(c.max_move_px, move(u, v));
  return c;
}

bool has_square_pixels(const double K[3][3]) {
  const double f = K[0][0];
  return f > 0 && std::abs(K[0][1]) <= kIntrinsicsTol * f &&
         std::abs(K[1][1] / f - 1) <= kIntrinsicsTol && K[1][0] == 0 && K[2][0] == 0 &&
         K[2][1] == 0 && K[2][2] == 1;
}

RtkProjection rtk_projection(const double K[3][3], const double R[3][3], const double source_w[3],
                             int width, int height, double pitch_mm, const std::string& where) {
  const double f = K[0][0];
  if (!has_square_pixels(K)) {
    std::ostringstream m;
    m.precision(6);
    m << where << ": K has skew " << K[0][1] << " px and aspect fy/fx " << K[1][1] / f
      << "; RTK's geometry (9 numbers a view, one pixel spacing) holds only square pixels "
         "without skew, so this view cannot be exported exactly to rtk (use --format csv, "
         "json or projtable, which keep the full 3x4 matrix, or --square-pixels PX for the "
         "nearest square-pixel camera: it moves this view's image points by up to "
      << nearest_square_pixel_camera(K, width, height).max_move_px << " px)";
    throw RtkRepresentationError(m.str());
  }
  const double u0 = K[0][2], v0 = K[1][2];
  // RTK's detector frame in the world: row = camera x (u), column = -camera y (v up), so
  // that normal = row x column = -camera z points from the detector towards the source.
  double row[3], col[3], n[3];
  for (int j = 0; j < 3; ++j) {
    row[j] = R[0][j];
    col[j] = -R[1][j];
    n[j] = -R[2][j];
  }
  // The detector origin of RTK, (0, 0) mm: the world point under the image centre pixel.
  const double uc = 0.5 * (width - 1), vc = 0.5 * (height - 1);
  const double d_cam[3] = {(uc - u0) * pitch_mm, (vc - v0) * pitch_mm, f * pitch_mm};
  double det_w[3];
  for (int j = 0; j < 3; ++j)
    det_w[j] = source_w[j] + R[0][j] * d_cam[0] + R[1][j] * d_cam[1] + R[2][j] * d_cam[2];

  RtkProjection p;
  // As rtk::ThreeDCircularProjectionGeometry::AddProjection(source, detector, row, column).
  p.sid_mm = dot(n, source_w);
  double s_minus_d[3] = {source_w[0] - det_w[0], source_w[1] - det_w[1], source_w[2] - det_w[2]};
  p.sdd_mm = dot(n, s_minus_d);
  p.source_offset_x_mm = dot(source_w, row);
  p.source_offset_y_mm = dot(source_w, col);
  p.projection_offset_x_mm = dot(det_w, row);
  p.projection_offset_y_mm = dot(det_w, col);

  // The rotation with rows (row, col, n) as Rz(a) Rx(b) Ry(c); RTK stores the negated
  // angles and negates them again when it builds the matrix.
  const double m[3][3] = {{row[0], row[1], row[2]}, {col[0], col[1], col[2]}, {n[0], n[1], n[2]}};
  // c from the third row; then N = m Ry(c)^T = Rz(a) Rx(b) gives a and b from entries of
  // size ~1, which stays exact near the out-of-plane lock (b = +-90 deg), where the
  // textbook formulas divide by cos b.
  const double c = std::atan2(-m[2][0], m[2][2]);
  const double cc = std::cos(c), sc = std::sin(c);
  double N[3][3];
  for (int i = 0; i < 3; ++i) {
    N[i][0] = m[i][0] * cc + m[i][2] * sc;
    N[i][1] = m[i][1];
    N[i][2] = -m[i][0] * sc + m[i][2] * cc;
  }
  const double a = std::atan2(N[1][0], N[0][0]);
  const double b = std::atan2(N[2][1], N[2][2]);
  double back[3][3];
  euler_zxy(b, c, a, back);
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      if (std::abs(back[i][j] - m[i][j]) > kRotationTol)
        throw RtkRepresentationError(where + ": the detector orientation is not a rotation that "
                                     "RTK's ZXY angles reproduce (a bad pose)");
  p.out_of_plane_deg = -b * kRadToDeg;
  p.gantry_deg = -c * kRadToDeg;
  p.in_plane_deg = -a * kRadToDeg;

  // RTK's matrix: T(sx - px, sy - py) Mag(-SDD, -SID) T(-sx, -sy, 0) Rot, with Rot rebuilt
  // from the angles as written (so that the reader's consistency check sees its own value).
  euler_zxy(-p.out_of_plane_deg / kRadToDeg, -p.gantry_deg / kRadToDeg,
            -p.in_plane_deg / kRadToDeg, back);
  const double sx = p.source_offset_x_mm, sy = p.source_offset_y_mm;
  const double dx = sx - p.projection_offset_x_mm, dy = sy - p.projection_offset_y_mm;
  // rows of Mag(-SDD, -SID) T(-sx, -sy, 0) applied to (Rot X): (-SDD (x - sx), -SDD (y - sy),
  // z - SID); then T(dx, dy) adds dx, dy times the third row.
  for (int j = 0; j < 3; ++j) {
    const double third = back[2][j];
    p.matrix[0][j] = -p.sdd_mm * back[0][j] + dx * third;
    p.matrix[1][j] = -p.sdd_mm * back[1][j] + dy * third;
    p.matrix[2][j] = third;
  }
  p.matrix[0][3] = p.sdd_mm * sx - dx * p.sid_mm;
  p.matrix[1][3] = p.sdd_mm * sy - dy * p.sid_mm;
  p.matrix[2][3] = -p.sid_mm;
  return p;
}

}  // namespace carm::exporter
