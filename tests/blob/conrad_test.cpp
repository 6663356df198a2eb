// Real geometry through the blob: 3x4 projection matrices of a real Siemens Artis-class
// C-arm run (../shared/data/conrad-artis-projtable, CONRAD, Maier et al. 2013) are split into
// K [R | t], stored as a PER_VIEW model, written, read back, and evaluated. The pixels it
// gives must match the real matrices' own projections.
//
// These matrices are mirrored: det P(:, 1:3) < 0 while points in front have w > 0, which
// no K = [f 0 u0; 0 f v0; 0 0 1] (f > 0) times a rotation can express. The test therefore
// works in the left-right flipped image, u' = (W - 1) - u, i.e. with F * P.
#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <Eigen/LU>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "blob/blob.hpp"

using namespace carm::fit;

namespace {

struct RealView {
  double primary_deg, secondary_deg;
  Mat34 P;
};

std::vector<RealView> read_projtable(const std::string& path) {
  std::ifstream in(path);
  std::vector<RealView> views;
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("@", 0) != 0) continue;
    RealView v;
    in >> v.primary_deg >> v.secondary_deg;
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 4; ++c) in >> v.P(r, c);
    if (in) views.push_back(v);
  }
  return views;
}

// P = s K [R | t] with K upper triangular, K(2,2) = 1, det R = +1 (RQ by a reversed Cholesky).
void split_projection(const Mat34& P, Mat3* K, Mat3* R, Vec3* t) {
  const Mat3 M = P.leftCols<3>();
  Mat3 J = Mat3::Zero();
  J(0, 2) = J(1, 1) = J(2, 0) = 1;
  const Mat3 L = (J * (M * M.transpose()) * J).llt().matrixL();
  *K = J * L * J;  // upper triangular, K K^T = M M^T
  *R = K->inverse() * M;
  *t = K->inverse() * P.col(3);
  const double s = (*K)(2, 2);
  *K /= s;
}

}  // namespace

TEST(RealGeometry, ConradProjectionMatricesSurviveThePerViewBlob) {
  const std::string path =
      std::string(CARM_SHARED_DIR) + "/data/conrad-artis-projtable/projTable.txt";
  if (!std::filesystem::exists(path)) GTEST_SKIP() << "shared data absent: " << path;
  const std::vector<RealView> all = read_projtable(path);
  ASSERT_EQ(all.size(), 494u) << "the projTable lists 494 matrices";

  Model m;
  m.kind = ModelKind::PerView;
  m.image_width = 1240;
  m.image_height = 960;
  m.pixel_pitch_mm = 0.308;
  std::vector<Mat34> real;
  std::vector<Mat3> Ks;
  for (std::size_t i = 0; i < all.size(); i += 49) {  // 11 views over the whole run
    Mat3 flip = Mat3::Identity();
    flip(0, 0) = -1;
    flip(0, 2) = m.image_width - 1.0;
    const Mat34 P = flip * all[i].P;
    ASSERT_GT(P.leftCols<3>().determinant(), 0) << "view " << i << " is not mirrored after all";
    Mat3 K, R;
    Vec3 t;
    split_projection(P, &K, &R, &t);
    EXPECT_NEAR(K(0, 0) / K(1, 1), 1.0, 0.01) << "view " << i << ": pixels not square";
    PerViewCamera c;
    c.f = 0.5 * (K(0, 0) + K(1, 1));  // the blob's K has square pixels and no skew
    c.u0 = K(0, 2);
    c.v0 = K(1, 2);
    c.R = R;
    c.t = t;
    m.view_cams.push_back(c);
    m.domain.views.push_back({all[i].primary_deg, all[i].secondary_deg, 1200.0});
    real.push_back(P);
    Ks.push_back(K);
  }
  Domain& d = m.domain;
  d.alpha_min_deg = d.beta_min_deg = -180;
  d.alpha_max_deg = d.beta_max_deg = 180;
  d.sid_min_mm = d.sid_max_mm = 1200;
  d.angle_tol_deg = 0.01;
  d.sid_tol_mm = 0.5;

  const Model back = decode_blob(encode_blob(m));
  for (std::size_t j = 0; j < real.size(); ++j) {
    const ViewKey& v = back.domain.views[j];
    Pose pose;
    ASSERT_EQ(reference_eval(back, v.alpha_deg, v.beta_deg, v.sid_mm, &pose), EvalStatus::Ok);
    EXPECT_EQ(pose.flags & kNotCalibratedView, 0u);
    // Stored exactly: the pose is the split's own K [R | t] with the square-pixel K.
    const PerViewCamera& c = m.view_cams[j];
    Mat3 K_sq;
    K_sq << c.f, 0, c.u0, 0, c.f, c.v0, 0, 0, 1;
    Mat34 Rt;
    Rt << back.view_cams[j].R, c.t;
    EXPECT_LT((pose.P - K_sq * Rt).cwiseAbs().maxCoeff(), 1e-9 * pose.P.cwiseAbs().maxCoeff());
    // Against the real matrix, the only error is what the square-pixel, zero-skew K drops:
    // du = (fx - f) xn + skew yn, dv = (fy - f) yn, with |xn|, |yn| <= 0.3 checked below.
    const Mat3& K = Ks[j];
    const double h = 0.5 * std::abs(K(0, 0) - K(1, 1)) * 0.3, sk = std::abs(K(0, 1)) * 0.3;
    const double allowed = std::hypot(h + sk, h) + 1e-6;
    double worst = 0;
    for (double x = -50; x <= 50; x += 25)
      for (double y = -50; y <= 50; y += 25)
        for (double z = -50; z <= 50; z += 25) {
          const Vec3 X(x, y, z), cam = back.view_cams[j].R * X + c.t;
          ASSERT_GT(cam.z(), 0) << "point behind the source, view " << j;
          ASSERT_LE(std::max(std::abs(cam.x()), std::abs(cam.y())) / cam.z(), 0.3);
          Eigen::Vector2d mine;
          ASSERT_TRUE(project(pose.P, X, &mine));
          const Eigen::Vector2d theirs = (real[j].leftCols<3>() * X + real[j].col(3)).hnormalized();
          worst = std::max(worst, (mine - theirs).norm());
        }
    EXPECT_LE(worst, allowed) << "view " << j;
    RecordProperty("view" + std::to_string(j) + "_px", std::to_string(worst));
  }
}
