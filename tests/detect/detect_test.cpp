// Detection against truth the detector did not produce: images rendered by tools/xray_sim
// through tools/sim's true projection matrices, compared with the projections of the
// board's control points under the same matrices.
#include "detect/detect.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "board/board.hpp"
#include "imageio/imageio.hpp"
#include "sim/sim.hpp"
#include "xray_sim/xray_sim.hpp"

using namespace carm::fit;

namespace {

// Named tolerances: the brief's accuracy targets at typical noise.
constexpr double kMaxBiasPx = 0.05;
constexpr double kMaxRmsPx = 0.1;
// Any labelled point farther than this from the truth of its id is a wrong label.
constexpr double kWrongLabelPx = 2.0;

struct Score {
  int n = 0, wrong = 0;
  double bias_u = 0, bias_v = 0, rms = 0;
};

// `to_image` maps the renderer's pixel to the tested image's pixel (crop, flip, rotate).
template <class F>
Score score(const ViewDetection& d, const Board& b, const Mat34& P, F to_image) {
  Score s;
  double su = 0, sv = 0, ss = 0;
  for (const DetectedPoint& p : d.points) {
    Eigen::Vector2d uv;
    EXPECT_TRUE(project(P, b.points.at(p.id), &uv));
    const Eigen::Vector2d t = to_image(uv);
    const double du = p.u - t.x(), dv = p.v - t.y();
    if (std::hypot(du, dv) > kWrongLabelPx) {
      ++s.wrong;
      continue;
    }
    ++s.n;
    su += du;
    sv += dv;
    ss += du * du + dv * dv;
  }
  if (s.n) {
    s.bias_u = su / s.n;
    s.bias_v = sv / s.n;
    s.rms = std::sqrt(ss / s.n);
  }
  return s;
}

XrayOptions test_options(std::uint64_t seed) {
  XrayOptions o;
  o.supersample = 2;  // keeps the suite fast; the bench uses 3
  o.seed = seed;
  return o;
}

Eigen::Vector2d same(const Eigen::Vector2d& x) {
  return x;
}

}  // namespace

TEST(Render, LineIntegralMatchesTheGeometry) {
  Board b = default_board();
  const SimCarm carm = default_carm();
  // Frontal view of the fixed C-arm: rays through chosen board points.
  const Mat34 P = carm.P(0, 0, 1000);
  // Point on the row wire y = -120 midway between crossings x = -120 and -110.
  Eigen::Vector2d uv;
  ASSERT_TRUE(project(P, Eigen::Vector3d(-115, -120, 0), &uv));
  const Eigen::Matrix3d M = P.leftCols<3>();
  const Eigen::Vector3d C = -M.inverse() * P.col(3);
  const Eigen::Vector3d d = (Eigen::Vector3d(-115, -120, 0) - C).normalized();
  // Chord through a round wire whose axis is along X: 2 rho / |(d.y, d.z)|.
  const double s = std::hypot(d.y(), d.z());
  const double expect =
      b.material.wire_mu_per_mm * 1.0 / s +
      b.material.substrate_mu_per_mm * b.material.substrate_thickness_mm / std::abs(d.z());
  EXPECT_NEAR(xray_line_integral(b, P, uv.x(), uv.y()), expect, 1e-9);
  // A ray through an empty cell corner region: substrate only.
  ASSERT_TRUE(project(P, Eigen::Vector3d(-112.5, -117.5, 0), &uv));
  const Eigen::Vector3d d2 = (Eigen::Vector3d(-112.5, -117.5, 0) - C).normalized();
  EXPECT_NEAR(xray_line_integral(b, P, uv.x(), uv.y()),
              b.material.substrate_mu_per_mm * b.material.substrate_thickness_mm / std::abs(d2.z()),
              1e-9);
}

TEST(Render, IsSeededAndSixteenBit) {
  const Board b = default_board();
  const Mat34 P = default_carm().P(10, 20, 1000);
  XrayOptions o = test_options(5);
  o.width = o.height = 256;  // a corner of the detector is enough here
  const cv::Mat a = render_xray(b, P, o), c = render_xray(b, P, o);
  EXPECT_EQ(a.type(), CV_16U);
  EXPECT_EQ(cv::norm(a, c, cv::NORM_INF), 0.0);
  o.seed = 6;
  EXPECT_GT(cv::norm(a, render_xray(b, P, o), cv::NORM_INF), 0.0);
  double lo, hi;
  cv::minMaxLoc(a, &lo, &hi);
  EXPECT_LE(hi, 16383.0);
}

class DetectViews : public ::testing::TestWithParam<std::tuple<double, double, bool>> {};

TEST_P(DetectViews, LabelsAreRightAndAccurate) {
  const auto [alpha, beta, roll] = GetParam();
  const Board b = default_board();
  const SimCarm carm = roll ? random_carm(11, {true, false}) : default_carm();
  const Mat34 P = carm.P(alpha, beta, 1000);
  const cv::Mat img = render_xray(b, P, test_options(7));
  const ViewDetection d = detect_view(img, b, DetectOptions());
  ASSERT_TRUE(d.ok) << d.reason;
  const Score s = score(d, b, P, same);
  EXPECT_EQ(s.wrong, 0);
  EXPECT_GE(s.n, 450) << "coverage " << d.coverage;
  EXPECT_LE(std::abs(s.bias_u), kMaxBiasPx);
  EXPECT_LE(std::abs(s.bias_v), kMaxBiasPx);
  EXPECT_LE(s.rms, kMaxRmsPx);
  EXPECT_GT(d.local_fit_rms_px, 0.0);
  EXPECT_LT(d.homography_rms_px, 0.2);
}

INSTANTIATE_TEST_SUITE_P(PaperGridCorners, DetectViews,
                         ::testing::Values(std::make_tuple(0.0, 0.0, false),
                                           std::make_tuple(-30.0, -45.0, false),
                                           std::make_tuple(30.0, 30.0, true)));

TEST(Detect, MirroredRotatedAndCroppedViewsAreLabelledOrRefused) {
  const Board b = default_board();
  const Mat34 P = default_carm().P(20, -10, 1000);
  const cv::Mat img = render_xray(b, P, test_options(8));
  const int W = img.cols, H = img.rows;
  // Mirror: u -> W - 1 - u. A mirrored image is a left-handed view of the board: the
  // code must still name every crossing.
  cv::Mat m;
  cv::flip(img, m, 1);
  ViewDetection d = detect_view(m, b, DetectOptions());
  ASSERT_TRUE(d.ok) << d.reason;
  Score s = score(d, b, P,
                  [&](const Eigen::Vector2d& x) { return Eigen::Vector2d(W - 1 - x.x(), x.y()); });
  EXPECT_EQ(s.wrong, 0);
  EXPECT_GE(s.n, 450);
  EXPECT_LE(s.rms, kMaxRmsPx);
  // Rotation by 90 degrees clockwise: (u, v) -> (H - 1 - v, u).
  cv::Mat r;
  cv::rotate(img, r, cv::ROTATE_90_CLOCKWISE);
  d = detect_view(r, b, DetectOptions());
  ASSERT_TRUE(d.ok) << d.reason;
  s = score(d, b, P,
            [&](const Eigen::Vector2d& x) { return Eigen::Vector2d(H - 1 - x.y(), x.x()); });
  EXPECT_EQ(s.wrong, 0);
  EXPECT_GE(s.n, 450);
  // Partial views: crops of shrinking size. Each is either labelled without a single
  // wrong id, or refused with a reason; the big ones must be labelled.
  const int sizes[] = {400, 250, 180, 130, 100};
  int labelled = 0;
  for (int k = 0; k < 5; ++k) {
    const int cs = sizes[k], x0 = 300 + 37 * k, y0 = 260 + 23 * k;
    const cv::Mat crop = img(cv::Rect(x0, y0, cs, cs)).clone();
    d = detect_view(crop, b, DetectOptions());
    if (!d.ok) {
      EXPECT_FALSE(d.reason.empty());
      continue;
    }
    ++labelled;
    s = score(d, b, P,
              [&](const Eigen::Vector2d& x) { return Eigen::Vector2d(x.x() - x0, x.y() - y0); });
    EXPECT_EQ(s.wrong, 0) << "crop " << cs;
    EXPECT_LE(s.rms, kMaxRmsPx) << "crop " << cs;
  }
  EXPECT_GE(labelled, 2);
}

// The wires' diameter the detector measures in the image (ViewDetection::wire_diameter_px;
// its filters are sized at 3/4 of it): against the projected diameter of the board's wires
// (truth from the geometry), for 1 mm wires and for a board with 2 mm wires. (Labelling 2 mm
// wires with 1 mm dots is not asked for: the blur the wide wires need blurs the dots away.)
TEST(Detect, WireWidthIsEstimatedFromTheImage) {
  const Mat34 P = default_carm().P(20, 10, 1000);
  Eigen::Matrix3d T = Eigen::Matrix3d::Identity();
  T(0, 2) = T(1, 2) = -256;  // the centre 512 x 512 of the detector
  const Mat34 Pc = T * P;
  XrayOptions o = test_options(5);
  o.width = o.height = 512;
  Eigen::Vector2d a, c;
  ASSERT_TRUE(project(Pc, Eigen::Vector3d(-5, 0, 0), &a));
  ASSERT_TRUE(project(Pc, Eigen::Vector3d(5, 0, 0), &c));
  const double px_per_mm = (c - a).norm() / 10.0;
  for (double wire_mm : {1.0, 2.0}) {
    Board b = default_board();
    derive_regular_board(&b, wire_mm, 3.0);
    const ViewDetection d = detect_view(render_xray(b, Pc, o), b, DetectOptions());
    EXPECT_NEAR(d.wire_diameter_px, wire_mm * px_per_mm, 0.2 * wire_mm * px_per_mm) << wire_mm;
  }
}

TEST(Detect, TooSmallAPatchIsRefusedNotGuessed) {
  const Board b = default_board();
  const Mat34 P = default_carm().P(0, 0, 1000);
  const cv::Mat img = render_xray(b, P, test_options(9));
  // About 2 x 2 cells: the code cannot name them; the view must be refused.
  const cv::Mat crop = img(cv::Rect(500, 500, 70, 70)).clone();
  const ViewDetection d = detect_view(crop, b, DetectOptions());
  EXPECT_FALSE(d.ok);
  EXPECT_TRUE(d.points.empty());
  EXPECT_FALSE(d.reason.empty());
}

TEST(Detect, NoBoardIsRefusedWithAReason) {
  cv::Mat noise(512, 512, CV_16U);
  cv::randn(noise, 10000, 100);
  const ViewDetection d = detect_view(noise, default_board(), DetectOptions());
  EXPECT_FALSE(d.ok);
  EXPECT_FALSE(d.reason.empty());
}

TEST(Detect, RealDicomWithoutMarkersGivesPerViewMessages) {
  const std::string p = std::string(CARM_SHARED_DIR) + "/data/dicom-ge-innova-phantom/IM8.dcm";
  if (!std::ifstream(p).good()) GTEST_SKIP() << p << " not found";
  // A coronary phantom, no calibration board: every frame must be refused by name, with
  // the angles read from the tags, and no exception.
  std::vector<ViewDetection> dets;
  const Dataset d =
      detect_dataset({p}, default_board(), DetectOptions(), {}, nullptr, nullptr, &dets);
  EXPECT_EQ(dets.size(), 8u);
  EXPECT_TRUE(d.views.empty());
  ASSERT_EQ(d.warnings.size(), 8u);
  EXPECT_NE(d.warnings[0].find("IM8.dcm frame 1"), std::string::npos) << d.warnings[0];
  EXPECT_EQ(d.width, 512);
  EXPECT_NEAR(d.pixel_spacing_mm, 0.390625, 1e-12);
}

TEST(Detect, PngWithoutGeometryIsRefusedByName) {
  const Board b = default_board();
  XrayOptions o = test_options(3);
  o.width = o.height = 64;
  const cv::Mat img = render_xray(b, default_carm().P(0, 0, 1000), o);
  const std::string p = testing::TempDir() + "carm_nogeo.png";
  cv::Mat img16 = img;
  std::vector<unsigned char> buf;
  ASSERT_TRUE(cv::imencode(".png", img16, buf));
  std::ofstream(p, std::ios::binary)
      .write(reinterpret_cast<const char*>(buf.data()), std::streamsize(buf.size()));
  try {
    detect_dataset({p}, b, DetectOptions());
    FAIL() << "expected a refusal";
  } catch (const std::exception& e) {
    EXPECT_NE(std::string(e.what()).find(p), std::string::npos);
    // A PNG has no tags: it is never asked for one (issue 12).
    EXPECT_NE(std::string(e.what()).find("carries no acquisition geometry"), std::string::npos);
    EXPECT_EQ(std::string(e.what()).find("(0018,"), std::string::npos);
  }
  std::remove(p.c_str());
}

// A JPEG is told by its bytes and refused with the reason (lossy), whatever its name; it is
// never asked for DICOM tags, even with the geometry supplied.
TEST(Detect, JpegIsRefusedWithTheReasonNotAskedForTags) {
  const Board b = default_board();
  const std::string p = testing::TempDir() + "carm_view_jpeg.png";  // named .png on purpose
  std::vector<unsigned char> buf;
  ASSERT_TRUE(cv::imencode(".jpg", cv::Mat(64, 64, CV_8U, cv::Scalar(120)), buf));
  std::ofstream(p, std::ios::binary)
      .write(reinterpret_cast<const char*>(buf.data()), std::streamsize(buf.size()));
  for (const bool supplied : {false, true}) {
    std::vector<DetectGeometry> geo;
    if (supplied) geo.push_back({0.0, 0.0, 1000.0});
    try {
      detect_dataset({p}, b, DetectOptions(), geo, nullptr, nullptr, nullptr);
      FAIL() << "expected a refusal";
    } catch (const ImageError& e) {
      const std::string m = e.what();
      EXPECT_EQ(m.rfind(p + ": JPEG, not read", 0), 0u) << m;
      EXPECT_EQ(m.find("(0018,"), std::string::npos) << m;
    }
  }
  std::remove(p.c_str());
}

// One dataset is one detector: a file whose Imager Pixel Spacing differs from the files
// before it (binning or zoom changed) is refused by name, not silently given the first
// file's spacing.
TEST(Detect, MixedPixelSpacingIsRefusedByName) {
  const Board b = default_board();
  XrayOptions o = test_options(3);
  o.width = o.height = 64;
  const cv::Mat img = render_xray(b, default_carm().P(0, 0, 1000), o);
  ImageMeta meta;
  meta.has_alpha = meta.has_beta = meta.has_sid = meta.has_spacing = true;
  meta.sid_mm = 1000;
  meta.bits_stored = 16;
  const std::string p1 = testing::TempDir() + "carm_spacing_a.dcm";
  const std::string p2 = testing::TempDir() + "carm_spacing_b.dcm";
  meta.pixel_spacing_mm = 0.2;
  write_dicom_atomic(p1, {img}, meta);
  meta.pixel_spacing_mm = 0.4;
  write_dicom_atomic(p2, {img}, meta);
  try {
    detect_dataset({p1, p2}, b, DetectOptions());
    FAIL() << "expected a refusal";
  } catch (const ImageError& e) {
    const std::string m = e.what();
    EXPECT_EQ(m.rfind(p2, 0), 0u) << m;  // starts with the second file
    EXPECT_NE(m.find("(0018,1164)"), std::string::npos) << m;
    EXPECT_NE(m.find(p1), std::string::npos) << m;
  }
  // The same spacing twice goes through (both views are refused for want of a board).
  write_dicom_atomic(p2, {img}, meta);
  meta.pixel_spacing_mm = 0.4;
  write_dicom_atomic(p1, {img}, meta);
  const Dataset d = detect_dataset({p1, p2}, b, DetectOptions());
  EXPECT_EQ(d.pixel_spacing_mm, 0.4);
  std::remove(p1.c_str());
  std::remove(p2.c_str());
}
