// Plate labelling against truth the labeller did not produce: blobs placed at the true
// projections of the plate's beads (tools/sim's projection matrices), sized by their
// projected diameter, then cropped, mirrored, cluttered; every label checked against the
// projection of its id.
#include "detect/plate_label.hpp"

#include <gtest/gtest.h>

#include <Eigen/SVD>
#include <cmath>
#include <cstdio>
#include <random>

#include "sim/sim.hpp"

using namespace carm::fit;

namespace {

constexpr double kWrongLabelPx = 1.0;  // a label farther than this from its bead's projection

std::vector<Blob> project_plate(const BeadPhantom& p, const Mat34& P, std::vector<int>* ids) {
  std::vector<Blob> out;
  ids->clear();
  Eigen::JacobiSVD<Eigen::Matrix<double, 3, 4>> svd(P, Eigen::ComputeFullV);
  const Eigen::Vector4d Ch = svd.matrixV().col(3);
  const Eigen::Vector3d source = Ch.head<3>() / Ch.w();
  for (const Bead& b : p.beads) {
    // The shadow's radius: the projection of a radius across the ray (a sphere's shadow is
    // round, whatever the plate's tilt).
    const Eigen::Vector3d ray = (b.position_mm - source).normalized();
    const Eigen::Vector3d across = ray.cross(Eigen::Vector3d(0, 0, 1)).normalized();
    Eigen::Vector2d c, e;
    EXPECT_TRUE(project(P, b.position_mm, &c));
    EXPECT_TRUE(project(P, b.position_mm + across * b.diameter_mm / 2, &e));
    Blob bl;
    bl.u = c.x(), bl.v = c.y();
    bl.diameter_px = 0.87 * 2 * (e - c).norm();  // the FWHM of a blurred sphere, roughly
    out.push_back(bl);
    ids->push_back(b.id);
  }
  return out;
}

// Wrong labels: a label whose blob is not at its id's projection.
int wrong_labels(const PlateLabelling& l, const std::vector<Blob>& blobs, const BeadPhantom& p,
                 const Mat34& P, bool mirrored = false, double width = 0) {
  int wrong = 0;
  const auto X = bead_points(p);
  for (const PlateLabel& lab : l.labels) {
    Eigen::Vector2d c;
    EXPECT_TRUE(project(P, X.at(lab.id), &c));
    if (mirrored) c.x() = width - 1 - c.x();
    wrong += std::hypot(blobs[size_t(lab.blob)].u - c.x(), blobs[size_t(lab.blob)].v - c.y()) > kWrongLabelPx;
  }
  return wrong;
}

// The image direction (deg, +u towards +v) of the plate's +X and +Y at its centre.
std::pair<double, double> axes_deg(const Mat34& P) {
  Eigen::Vector2d o, x, y;
  project(P, Eigen::Vector3d(0, 0, 0), &o);
  project(P, Eigen::Vector3d(1, 0, 0), &x);
  project(P, Eigen::Vector3d(0, 1, 0), &y);
  return {std::atan2(x.y() - o.y(), x.x() - o.x()) * 180 / M_PI,
          std::atan2(y.y() - o.y(), y.x() - o.x()) * 180 / M_PI};
}

const std::pair<double, double> kViews[] = {{0, 0},   {25, 0},    {-40, 15}, {60, -20},
                                            {-60, 30}, {30, -40}, {-20, 25}, {10, 40}};

}  // namespace

TEST(PlateLabel, MarkerPlateAtManyOrientationsAndMirrored) {
  const BeadPhantom p = builtin_sphere_plate(true);
  const SimCarm carm = default_carm();
  for (const auto& [a, b] : kViews) {
    const Mat34 P = carm.P(a, b, 1000);
    std::vector<int> ids;
    std::vector<Blob> blobs = project_plate(p, P, &ids);
    const PlateLabelling l = label_plate(blobs, p, PlateLabelOptions());
    ASSERT_TRUE(l.ok) << a << ", " << b << ": " << l.reason;
    EXPECT_EQ(l.labels.size(), 25u);
    EXPECT_EQ(wrong_labels(l, blobs, p, P), 0);
    EXPECT_EQ(l.n_markers_seen, 1);
    EXPECT_EQ(l.placements, 1);
    EXPECT_LT(l.homography_rms_px, 0.01);  // exact projections: a plane's homography is exact
    // Mirrored read-out: the plate looks seen from its back; the markers still label it.
    for (Blob& bl : blobs) bl.u = 1023 - bl.u;
    const PlateLabelling m = label_plate(blobs, p, PlateLabelOptions());
    ASSERT_TRUE(m.ok) << m.reason;
    EXPECT_EQ(wrong_labels(m, blobs, p, P, true, 1024), 0);
  }
}

TEST(PlateLabel, PartialViewsAreLabelledWhenAMarkerPinsThemElseRefused) {
  const BeadPhantom p = builtin_sphere_plate(true);
  const Mat34 P = default_carm().P(15, -10, 1000);
  std::vector<int> ids;
  const std::vector<Blob> all = project_plate(p, P, &ids);
  int labelled = 0, refused = 0;
  // Every window of 3 x 3 .. 5 x 4 nodes of the plate.
  for (int h = 3; h <= 5; ++h)
    for (int w = 3; w <= 5; ++w)
      for (int r0 = 0; r0 + h <= 5; ++r0)
        for (int c0 = 0; c0 + w <= 5; ++c0) {
          if (h == 5 && w == 5) continue;
          std::vector<Blob> blobs;
          bool marker_in = false;
          for (size_t k = 0; k < all.size(); ++k) {
            const int r = ids[k] / 5, c = ids[k] % 5;
            if (r < r0 || r >= r0 + h || c < c0 || c >= c0 + w) continue;
            blobs.push_back(all[k]);
            marker_in = marker_in || ids[k] == 1;
          }
          const PlateLabelling l = label_plate(blobs, p, PlateLabelOptions());
          EXPECT_EQ(wrong_labels(l, blobs, p, P), 0);
          if (!marker_in) {
            EXPECT_FALSE(l.ok) << "labelled without its marker";
          }
          labelled += l.ok;
          refused += !l.ok;
        }
  // 14 windows hold the marker; it cannot pin those where it sits on the window's mirror
  // axis (the 3 x 3 and 5-wide windows of columns 0 .. 2 and 0 .. 4).
  std::printf("windows labelled %d, refused %d\n", labelled, refused);
  EXPECT_GE(labelled, 6);
  EXPECT_GE(refused, 21);  // at least every window without the marker
}

TEST(PlateLabel, SymmetricPlateFromTheHint) {
  BeadPhantom p = builtin_sphere_plate(false);
  const SimCarm carm = default_carm();
  for (const auto& [a, b] : kViews) {
    const Mat34 P = carm.P(a, b, 1000);
    const auto [ax, ay] = axes_deg(P);
    std::vector<int> ids;
    std::vector<Blob> blobs = project_plate(p, P, &ids);
    p.hint = {ax + 20, ay - 15};  // a rough hint is enough
    PlateLabelling l = label_plate(blobs, p, PlateLabelOptions());
    ASSERT_TRUE(l.ok) << a << ", " << b << ": " << l.reason;
    EXPECT_EQ(wrong_labels(l, blobs, p, P), 0);
    EXPECT_EQ(l.labels.size(), 25u);
    // A hint 40 deg off: labelled right (the other placements are farther off) or refused.
    p.hint = {ax + 40, ay + 40};
    l = label_plate(blobs, p, PlateLabelOptions());
    EXPECT_EQ(wrong_labels(l, blobs, p, P), 0);
    // A hint half-way between two placements: refused, not guessed.
    p.hint = {ax + 44, ay + 44};
    l = label_plate(blobs, p, PlateLabelOptions());
    EXPECT_EQ(wrong_labels(l, blobs, p, P), 0);
    if (a == 0 && b == 0) {  // axes at right angles: the rotated placement is 46 deg off
      EXPECT_FALSE(l.ok);
      EXPECT_NE(l.reason.find("too close to tell"), std::string::npos) << l.reason;
    }
    // A partial view of a symmetric plate has several placements: refused.
    p.hint = {ax, ay};
    std::vector<Blob> part;
    for (size_t k = 0; k < blobs.size(); ++k)
      if (ids[k] % 5 != 4) part.push_back(blobs[k]);
    l = label_plate(part, p, PlateLabelOptions());
    EXPECT_FALSE(l.ok);
    EXPECT_TRUE(l.reason.find("the whole 5 x 5 grid must be in view") != std::string::npos ||
                l.reason.find("does not fit") != std::string::npos) << l.reason;
  }
}

TEST(PlateLabel, AmbiguousOrForeignBlobsAreRefusedNotGuessed) {
  const BeadPhantom p = builtin_sphere_plate(true);
  const Mat34 P = default_carm().P(30, 10, 1000);
  std::vector<int> ids;
  const std::vector<Blob> all = project_plate(p, P, &ids);
  // The marker's size half-way between normal and marker: refused.
  std::vector<Blob> b = all;
  double d_normal = b[0].diameter_px;
  b[1].diameter_px = d_normal * std::sqrt(5.0 / 3.0);
  PlateLabelling l = label_plate(b, p, PlateLabelOptions());
  EXPECT_FALSE(l.ok);
  EXPECT_NE(l.reason.find("neither clearly a marker nor clearly not"), std::string::npos) << l.reason;
  // A second large blob on another node: no placement has two markers.
  b = all;
  b[17].diameter_px = b[1].diameter_px;
  l = label_plate(b, p, PlateLabelOptions());
  EXPECT_FALSE(l.ok);
  EXPECT_NE(l.reason.find("no placement of the plate fits"), std::string::npos) << l.reason;
  // A foreign blob between nodes, inside the grid: the plate has no off-grid marker there.
  b = all;
  Blob extra = b[6];
  extra.u = 0.5 * (b[6].u + b[7].u), extra.v = 0.5 * (b[6].v + b[7].v);
  b.push_back(extra);
  l = label_plate(b, p, PlateLabelOptions());
  EXPECT_FALSE(l.ok) << "labelled with a foreign blob inside the grid";
  // A foreign blob far outside the grid is ignored.
  b = all;
  extra.u = b[0].u - 5 * (b[1].u - b[0].u), extra.v = b[0].v - 5 * (b[1].v - b[0].v);
  b.push_back(extra);
  l = label_plate(b, p, PlateLabelOptions());
  EXPECT_TRUE(l.ok) << l.reason;
  EXPECT_EQ(wrong_labels(l, b, p, P), 0);
  // Too few blobs.
  l = label_plate(std::vector<Blob>(all.begin(), all.begin() + 4), p, PlateLabelOptions());
  EXPECT_FALSE(l.ok);
}

TEST(PlateLabel, OffGridMarkerLabelsThePlate) {
  BeadPhantom p = builtin_sphere_plate(false);
  p.orientation = PlateOrientation::Markers;
  Bead m;
  m.id = 25;
  m.position_mm = Eigen::Vector3d(-30, -20, 0);  // between nodes (1, 0) and (1, 1)
  p.beads.push_back(m);
  const Mat34 P = default_carm().P(-20, 25, 1000);
  std::vector<int> ids;
  const std::vector<Blob> blobs = project_plate(p, P, &ids);
  const PlateLabelling l = label_plate(blobs, p, PlateLabelOptions());
  ASSERT_TRUE(l.ok) << l.reason;
  EXPECT_EQ(l.labels.size(), 26u);
  EXPECT_EQ(l.n_off_grid, 1);
  EXPECT_EQ(wrong_labels(l, blobs, p, P), 0);
}

TEST(PlateLabel, NeverAWrongLabelOverTheOrbit) {
  // Every 10 degrees of alpha and 20 of beta, both plates: labelled right or refused.
  const SimCarm carm = default_carm();
  int labelled = 0, views = 0, labelled_within_60 = 0, views_within_60 = 0;
  for (bool marker : {true, false}) {
    BeadPhantom p = builtin_sphere_plate(marker);
    for (double a = -120; a <= 120; a += 10)
      for (double b = -40; b <= 40; b += 20) {
        const Mat34 P = carm.P(a, b, 1000);
        const auto [ax, ay] = axes_deg(P);
        p.hint = {ax, ay};
        std::vector<int> ids;
        const std::vector<Blob> blobs = project_plate(p, P, &ids);
        const PlateLabelling l = label_plate(blobs, p, PlateLabelOptions());
        EXPECT_EQ(wrong_labels(l, blobs, p, P), 0) << a << ", " << b;
        labelled += l.ok;
        ++views;
        if (std::abs(a) <= 60) labelled_within_60 += l.ok, ++views_within_60;
      }
  }
  std::printf("orbit: %d of %d views labelled (%d of %d within 60 deg), the rest refused\n",
              labelled, views, labelled_within_60, views_within_60);
  // Within 60 degrees of alpha every view of both plates is labelled (130 of 130 when
  // written); beyond, the plate turns edge-on and views are refused.
  EXPECT_GE(labelled_within_60, views_within_60 * 9 / 10);
}
