// The dewarp plate against truth the fit did not produce: the hole centres of a plate
// mounted on the detector (tools/xray_sim's similarity mount) carried through the
// renderer's intensifier distortion (its own forward map and inverse), with Gaussian
// centre noise; labels are checked against the plate's true lattice indices and the
// corrected points against the true undistorted positions.
#include "detect/plate_dewarp.hpp"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <cstdio>
#include <random>

#include "board/bead_volume.hpp"
#include "board/beads.hpp"
#include "board/board.hpp"
#include "board/dewarp_plate.hpp"
#include "detect/detect.hpp"
#include "detect/lattice_label.hpp"
#include "detect/plate_image_dewarp.hpp"
#include "detect/volume_view.hpp"
#include "xray_sim/dewarp_plate_render.hpp"
#include "xray_sim/xray_sim.hpp"

using namespace carm::fit;

namespace {

constexpr int kSize = 1024;
constexpr double kNoisePx = 0.03;  // centre noise of a good blob detector at 15 px pitch

struct View {
  double alpha, beta;
};
const View kViews[] = {{0, 0}, {30, 20}, {-40, -25}};

// Noisy image centres of the plate's holes through ii, in a shuffled order.
struct Centres {
  std::vector<PlateHoleImage> holes;
  std::vector<Eigen::Vector2d> image;
};
Centres noisy_centres(const Intensifier& ii, double noise, std::uint64_t seed) {
  Centres c;
  c.holes = plate_hole_images(DewarpPlate(), PlateMount(), ii, kSize, kSize, 6.0);
  std::mt19937_64 rng(seed);
  std::shuffle(c.holes.begin(), c.holes.end(), rng);
  std::normal_distribution<double> g(0, noise);
  for (const PlateHoleImage& h : c.holes) c.image.push_back(h.image_px + Eigen::Vector2d(g(rng), g(rng)));
  return c;
}

}  // namespace

// Labels: every labelled hole's index is its true index less the seed's (the mount turns
// the plate by 0.03 rad only, so no lattice symmetry is involved), and nearly all are found.
TEST(LatticeLabel, LabelsMatchTheTrueIndices) {
  for (const View& v : kViews) {
    const Centres c = noisy_centres(realistic_intensifier_for_view(v.alpha, v.beta, kSize, kSize),
                                    kNoisePx, 7);
    const LatticeLabels L = label_lattice(c.image, LatticeKind::Hexagonal);
    ASSERT_TRUE(L.ok) << L.reason;
    EXPECT_NEAR(L.pitch_px, 15.5, 0.6);
    int seed = -1;
    for (size_t k = 0; k < L.i.size(); ++k)
      if (L.i[k] == 0 && L.j[k] == 0) seed = int(k);
    ASSERT_GE(seed, 0);
    int wrong = 0;
    for (size_t k = 0; k < L.i.size(); ++k) {
      if (L.i[k] == LatticeLabels::kUnlabelled) continue;
      wrong += L.i[k] != c.holes[k].i - c.holes[seed].i || L.j[k] != c.holes[k].j - c.holes[seed].j;
    }
    EXPECT_EQ(wrong, 0);
    EXPECT_GE(L.n_labelled, int(0.99 * c.holes.size()));
    EXPECT_GT(int(c.holes.size()), 3000);  // the plate: about 3400 holes a view
  }
}

// An edge dislocation (an extra half row, the Burgers vector a1 spread around the core as
// b theta / 2 pi) is a lattice locally everywhere but cannot be labelled consistently:
// refused, not guessed.
TEST(LatticeLabel, DislocationIsRefused) {
  const Centres c = noisy_centres(Intensifier(), 0.0, 3);
  const PlateMount m;
  const Eigen::Vector2d b = plate_undistorted_px(m, kSize, kSize, Eigen::Vector2d(6.2, 0)) -
                            plate_undistorted_px(m, kSize, kSize, Eigen::Vector2d::Zero());
  const Eigen::Vector2d core(660, 540);
  std::vector<Eigen::Vector2d> pts;
  for (const Eigen::Vector2d& q : c.image) {
    const Eigen::Vector2d r = q - core;
    if (r.norm() < 15.5) continue;  // the core itself
    double theta = std::atan2(r.y(), r.x());
    if (theta < 0) theta += 2 * 3.14159265358979;
    pts.push_back(q + b * theta / (2 * 3.14159265358979));
  }
  const LatticeLabels L = label_lattice(pts, LatticeKind::Hexagonal);
  EXPECT_FALSE(L.ok);
  EXPECT_GT(L.n_contradictions, 0);
  EXPECT_NE(L.reason.find("contradiction"), std::string::npos) << L.reason;
}

TEST(LatticeLabel, WrongKindIsRefused) {
  const Centres c = noisy_centres(Intensifier(), 0.0, 3);
  const LatticeLabels L = label_lattice(c.image, LatticeKind::Square);
  EXPECT_FALSE(L.ok);
  EXPECT_NE(L.reason.find("lattice refused"), std::string::npos);
}

// The plate dewarp on the realistic distortion: within the targets of issue 12 at the
// plate points (0.05 px) and at held-out points (0.1 px), after the gauge (one affine).
TEST(PlateDewarp, RecoversTheTrueUndistortedPoints) {
  for (const View& v : kViews) {
    const Intensifier ii = realistic_intensifier_for_view(v.alpha, v.beta, kSize, kSize);
    const Centres c = noisy_centres(ii, kNoisePx, 11);
    const LatticeLabels L = label_lattice(c.image, LatticeKind::Hexagonal);
    ASSERT_TRUE(L.ok) << L.reason;
    std::vector<Eigen::Vector2d> xy, img, truth;
    for (size_t k = 0; k < L.i.size(); ++k)
      if (L.i[k] != LatticeLabels::kUnlabelled) {
        xy.push_back(lattice_position(LatticeKind::Hexagonal, 6.2, L.i[k], L.j[k]));
        img.push_back(c.image[k]);
        truth.push_back(c.holes[k].undistorted_px);
      }
    const PlateDewarpResult r = fit_plate_dewarp(xy, img, kSize, kSize, kNoisePx);
    ASSERT_TRUE(r.ok) << r.reason;
    std::vector<Eigen::Vector2d> corrected;
    for (const Eigen::Vector2d& q : img) corrected.push_back(r.dewarp.apply(q));
    Eigen::Matrix<double, 2, 3> T;
    const double at_plate = rms_after_affine(truth, corrected, &T);
    // Without the gauge removed: both the dewarp and the renderer's distortion are the
    // identity to first order at the image centre, so they agree on the frame too.
    double raw = 0;
    for (size_t k = 0; k < truth.size(); ++k) raw += (truth[k] - corrected[k]).squaredNorm();
    raw = std::sqrt(raw / double(truth.size()));
    // Held out: random true points in the plate's reach, through the same distortion.
    std::mt19937_64 rng(5);
    std::uniform_real_distribution<double> U(0, kSize);
    double ss = 0;
    int n = 0;
    while (n < 2000) {
      const Eigen::Vector2d p(U(rng), U(rng));
      const Eigen::Vector2d q = intensifier_distort(ii, p);
      if (!r.dewarp.covers(q, -8)) continue;
      ss += (T * p.homogeneous() - r.dewarp.apply(q)).squaredNorm();
      ++n;
    }
    const double held_out = std::sqrt(ss / n);
    std::printf("view (%g, %g): degree %d, CV %.4f px, fit %.4f px, affine-only %.2f px; "
                "against truth: plate points %.4f px (%.4f px without the gauge), held-out %.4f px\n",
                v.alpha, v.beta, r.dewarp.degree, r.cv_rms_px_chosen, r.fit_rms_px,
                r.affine_rms_px, at_plate, raw, held_out);
    EXPECT_LE(at_plate, 0.05);
    EXPECT_LE(raw, 0.1);
    EXPECT_LE(held_out, 0.1);
    EXPECT_GE(r.dewarp.degree, 4);  // the distortion is of high order: the CV must see it
  }
}

TEST(PlateDewarp, RefusesASmallPatch) {
  const Centres c = noisy_centres(realistic_intensifier_for_view(0, 0, kSize, kSize), kNoisePx, 2);
  std::vector<Eigen::Vector2d> xy, img;
  for (size_t k = 0; k < c.holes.size(); ++k)
    if ((c.image[k] - Eigen::Vector2d(512, 512)).norm() < 200) {
      xy.push_back(c.holes[k].xy_mm);
      img.push_back(c.image[k]);
    }
  const PlateDewarpResult r = fit_plate_dewarp(xy, img, kSize, kSize, kNoisePx);
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.reason.find("cover"), std::string::npos) << r.reason;
}

// Labels one index off over a part of the plate (what a wrong link would give) leave a
// CV residual far above the centres' noise: refused.
TEST(PlateDewarp, RefusesWrongLabels) {
  const Centres c = noisy_centres(realistic_intensifier_for_view(0, 0, kSize, kSize), kNoisePx, 4);
  std::vector<Eigen::Vector2d> xy, img;
  for (size_t k = 0; k < c.holes.size(); ++k) {
    const PlateHoleImage& h = c.holes[k];
    xy.push_back(lattice_position(LatticeKind::Hexagonal, 6.2, h.i + (h.j > 5 ? 1 : 0), h.j));
    img.push_back(c.image[k]);
  }
  const PlateDewarpResult r = fit_plate_dewarp(xy, img, kSize, kSize, kNoisePx);
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.reason.find("cross-validated"), std::string::npos) << r.reason;
}
// A rendered plate image in every polarity: holes (bright in the raw image), holes
// display-inverted, and beads (dark): blobs -> lattice -> dewarp, the labels checked
// against the renderer's true indices, the corrected points against its true positions.
TEST(PlateImageDewarp, EveryPolarityIsLabelledAndDewarped) {
  constexpr int kSmall = 320;
  for (int variant = 0; variant < 3; ++variant) {
    DewarpPlate plate;
    plate.beads = variant == 2;
    XrayOptions xo;
    xo.width = xo.height = kSmall;
    xo.supersample = 2;
    xo.invert = variant == 1;
    xo.intensifier = realistic_intensifier_for_view(20, -10, kSmall, kSmall);
    const cv::Mat img = render_dewarp_plate(plate, PlateMount(), xo);
    const PlateImageDewarp r = dewarp_from_plate_image(img, plate);
    ASSERT_TRUE(r.ok) << "variant " << variant << ": " << r.reason;
    const std::vector<PlateHoleImage> truth =
        plate_hole_images(plate, PlateMount(), xo.intensifier, kSmall, kSmall, 0.0);
    // Each blob's true hole (the nearest, within 3 px), the seed's too.
    std::vector<int> match(r.blobs.blobs.size(), -1);
    int seed = -1;
    for (size_t k = 0; k < match.size(); ++k) {
      const Eigen::Vector2d c(r.blobs.blobs[k].u, r.blobs.blobs[k].v);
      for (size_t t = 0; t < truth.size(); ++t)
        if ((truth[t].image_px - c).norm() < 3) match[k] = int(t);
      if (r.labels.i[k] == 0 && r.labels.j[k] == 0) seed = int(k);
    }
    ASSERT_GE(seed, 0);
    ASSERT_GE(match[seed], 0);
    int wrong = 0, n = 0, fit_index = -1;
    std::vector<Eigen::Vector2d> und, corrected;
    for (size_t k = 0; k < match.size(); ++k) {
      if (r.labels.i[k] == LatticeLabels::kUnlabelled) continue;
      ++fit_index;  // the fit's points are the labelled blobs, in blob order
      ASSERT_GE(match[k], 0) << "a labelled blob that is no hole";
      const PlateHoleImage& h = truth[match[k]];
      wrong += r.labels.i[k] != h.i - truth[match[seed]].i || r.labels.j[k] != h.j - truth[match[seed]].j;
      ++n;
      if (!r.fit.inlier[fit_index]) continue;  // blobs biased at the field's edge
      und.push_back(h.undistorted_px);
      corrected.push_back(r.fit.dewarp.apply(Eigen::Vector2d(r.blobs.blobs[k].u, r.blobs.blobs[k].v)));
    }
    EXPECT_EQ(wrong, 0) << "variant " << variant;
    EXPECT_GT(n, 150) << "variant " << variant;
    const double e = rms_after_affine(und, corrected, nullptr);
    std::printf("variant %d: %d labelled, %zu inliers, degree %d, CV %.3f px, %.3f px against "
                "truth\n", variant, n, und.size(), r.fit.dewarp.degree, r.fit.cv_rms_px_chosen, e);
    EXPECT_LT(e, 0.08) << "variant " << variant;
  }
}

// A position whose plate image was refused refuses its view, whatever the phantom, and
// says so with the plate's own reason (the wire board, a sphere plate, a 3-D phantom).
TEST(PlateDewarp, RefusedPlateImageRefusesTheViewByName) {
  PlateDewarpResult refused;
  refused.reason = "plate dewarp refused: 12 labelled plate points, at least 60";
  DetectOptions opt;
  opt.plate_dewarp = &refused;
  const cv::Mat image(256, 256, CV_16U, cv::Scalar(1000));
  const std::string want =
      "the dewarp plate's image of this position was refused: " + refused.reason;
  ImageMeta meta;
  meta.sid_mm = 1000;
  meta.has_spacing = true;
  meta.pixel_spacing_mm = 0.4;
  for (const ViewDetection& d : {detect_view(image, default_board(), opt),
                                 detect_plate_view(image, builtin_sphere_plate(true), opt),
                                 detect_volume_frame(image, default_volume_phantom(), opt, meta)}) {
    EXPECT_FALSE(d.ok);
    EXPECT_EQ(d.reason, want);
  }
}
