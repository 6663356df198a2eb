// The fitter's geometry: rotations, rigid transforms, projections, rays and lattices. One
// module that every other uses, so that each formula is written once (in the manner of
// mrcal's poseutils).
//
// Conventions (docs/conventions.md gives the frames):
// - Units: mm and radians. Degrees only at the edges (read-outs), converted with kDegToRad
//   (and back, for reports, with kRadToDeg).
// - A rotation vector w is axis * angle (rad), right-handed; exp_so3(w) is the matrix that
//   turns by |w| about w / |w|.
// - A rigid transform is a 4 x 4 matrix T_a_b that maps points of frame b into frame a:
//   x_a = T_a_b x_b. Its rotation part is R_a_b, its translation the origin of b in a.
// - A camera is a 3 x 4 matrix P = s K [R | t] of any nonzero scale s, world mm ->
//   homogeneous px; R, t map world into the camera frame, whose z axis looks at the scene.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <vector>

namespace carm::fit {

using Mat3 = Eigen::Matrix3d;
using Vec3 = Eigen::Vector3d;
using Mat34 = Eigen::Matrix<double, 3, 4>;
using Mat4 = Eigen::Matrix4d;

constexpr double kPi = 3.14159265358979323846;
constexpr double kDegToRad = kPi / 180.0;
constexpr double kRadToDeg = 180.0 / kPi;

// [v]x: skew(v) u = v x u.
Mat3 skew(const Vec3& v);

// Rodrigues' formula, exact to rounding at every angle (series near 0).
Mat3 exp_so3(const Vec3& w);
// The rotation vector of R, with |w| in [0, pi].
Vec3 log_so3(const Mat3& R);
// Right Jacobian of exp_so3: exp(w + d) ~= exp(w) exp(Jr(w) d) for small d.
Mat3 so3_right_jacobian(const Vec3& w);
// The rotation nearest (Frobenius) to M: the Procrustes solution, and the chordal L2 mean
// of rotations whose sum is M. Never a reflection.
Mat3 nearest_rotation(const Mat3& M);

// T from its rotation and translation, and the inverse of a rigid T (exact, no LU).
Mat4 rigid(const Mat3& R, const Vec3& t);
Mat4 rigid_inverse(const Mat4& T);

// Pixel (u, v) of world point X under P; false when X is not in front (Z <= 0), which
// assumes a positive scale s.
bool project(const Mat34& P, const Vec3& X, Eigen::Vector2d* uv);

// The central ray of a camera of any nonzero scale: the source (camera centre) in world
// mm, and the unit direction from the source towards the scene.
struct Ray {
  Vec3 origin = Vec3::Zero(), direction = Vec3::UnitZ();
};
Ray central_ray(const Mat34& P);  // throws std::invalid_argument for a singular P

// The linear (algebraic) DLT camera of world points X and their pixels uv, parallel, n >= 6,
// after Hartley's normalisation of both (a similarity each, so that the equations are well
// conditioned and a determinant's sign is kept): the null vector of the 2n x 12 system,
// mapped back. Scale and sign arbitrary (|P| about 1 in the normalised frames); no
// refinement. Points in one plane leave it undetermined: callers check for that first.
Mat34 linear_dlt(const std::vector<Vec3>& X, const std::vector<Eigen::Vector2d>& uv);

// The point nearest to all rays (least squares on the squared distances). A 1e-9
// relative pull towards the world origin makes it defined when the rays are parallel
// (one view): then it is the point of the rays' line nearest to the origin.
Vec3 rays_centre(const std::vector<Ray>& rays);

// n x n x n points at pitch 2 half_span / (n - 1), spanning +-half_span mm around `centre`
// along the world axes. n >= 2. The isocentre lattice of the error and uncertainty figures.
std::vector<Vec3> lattice_around(const Vec3& centre, double half_span_mm = 100.0, int n = 5);

}  // namespace carm::fit
