// Predict and refine (fitter/detect/border.hpp): the board's outer ring (T-junctions, and
// L-junctions at the corners), which the ring test never finds, and a crossing whose centre
// is hidden, against the renderer's truth: the board's points projected by tools/sim's P.
// 512 x 512 crops of the 1024 x 1024 detector placed over a corner of the board.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "board/board.hpp"
#include "crop_views.hpp"
#include "detect/detect.hpp"
#include "sim/sim.hpp"
#include "xray_sim/xray_sim.hpp"

using namespace carm::fit;
using carm::fit::test::crop;

namespace {

constexpr double kWrongLabelPx = 0.5;  // farther than this from the truth: a wrong point
constexpr double kMaxRingRmsPx = 0.1;
constexpr double kMaxRingRmsDewarpedPx = 0.15;  // image intensifier + dewarp
constexpr double kMaxRingBiasPx = 0.03;
constexpr double kMaxInteriorRmsPx = 0.1;
constexpr int kSize = test::kCropSize;
constexpr double kMarginPx = 30;  // ring points this far inside the crop must be found

// The crop that puts board crossing (row, col) about 90 px inside it, on the board's side.
Mat34 crop_at_corner(const Board& b, const Mat34& P, int row, int col) {
  Eigen::Vector2d corner, centre;
  project(P, b.points.at(b.id(row, col)), &corner);
  project(P, b.points.at(b.id(b.grid.rows / 2, b.grid.cols / 2)), &centre);
  const double ox = centre.x() > corner.x() ? corner.x() - 90 : corner.x() + 90 - kSize;
  const double oy = centre.y() > corner.y() ? corner.y() - 90 : corner.y() + 90 - kSize;
  return crop(P, ox, oy);
}

XrayOptions options(std::uint64_t seed) {
  return test::crop_options(seed);
}

bool on_ring(const Board& b, int id) {
  const int k = id - b.grid.first_id, r = k / b.grid.cols, c = k % b.grid.cols;
  return r == 0 || c == 0 || r == b.grid.rows - 1 || c == b.grid.cols - 1;
}

struct Score {
  int ring = 0, interior = 0, wrong = 0, corners = 0;
  double ring_rms = 0, ring_bias_u = 0, ring_bias_v = 0, interior_rms = 0, max = 0;
};

Score score(const ViewDetection& d, const Board& b, const Mat34& P) {
  Score s;
  const int R = b.grid.rows - 1, C = b.grid.cols - 1;
  for (const DetectedPoint& p : d.points) {
    Eigen::Vector2d uv;
    EXPECT_TRUE(project(P, b.points.at(p.id), &uv));
    const double du = p.u - uv.x(), dv = p.v - uv.y(), e = std::hypot(du, dv);
    s.max = std::max(s.max, e);
    if (e > kWrongLabelPx) {
      ++s.wrong;
      continue;
    }
    if (on_ring(b, p.id)) {
      ++s.ring;
      s.ring_rms += e * e;
      s.ring_bias_u += du;
      s.ring_bias_v += dv;
      for (int id : {b.id(0, 0), b.id(0, C), b.id(R, 0), b.id(R, C)}) s.corners += p.id == id;
    } else {
      ++s.interior;
      s.interior_rms += e * e;
    }
  }
  if (s.ring) {
    s.ring_rms = std::sqrt(s.ring_rms / s.ring);
    s.ring_bias_u /= s.ring;
    s.ring_bias_v /= s.ring;
  }
  if (s.interior) s.interior_rms = std::sqrt(s.interior_rms / s.interior);
  return s;
}

// Ring points whose truth is at least kMarginPx inside the crop.
int ring_in_field(const Board& b, const Mat34& P) {
  int n = 0;
  for (const auto& [id, X] : b.points) {
    Eigen::Vector2d uv;
    if (on_ring(b, id) && project(P, X, &uv) && uv.x() >= kMarginPx && uv.y() >= kMarginPx &&
        uv.x() <= kSize - 1 - kMarginPx && uv.y() <= kSize - 1 - kMarginPx)
      ++n;
  }
  return n;
}

}  // namespace

// (alpha, beta, which corner: 0 = crossing (0, 0), 1 = crossing (rows-1, cols-1)).
class RingRecovered : public ::testing::TestWithParam<std::tuple<double, double, int>> {};

TEST_P(RingRecovered, OuterRingFoundAndAccurate) {
  const auto [alpha, beta, corner] = GetParam();
  const Board b = default_board();
  const int row = corner ? b.grid.rows - 1 : 0, col = corner ? b.grid.cols - 1 : 0;
  const Mat34 P = crop_at_corner(b, default_carm().P(alpha, beta, 1000), row, col);
  const cv::Mat img = render_xray(b, P, options(41 + corner));
  const ViewDetection d = detect_view(img, b, DetectOptions());
  ASSERT_TRUE(d.ok) << d.reason;
  const Score s = score(d, b, P);
  const int field = ring_in_field(b, P);
  std::printf(
      "view %.0f:%.0f corner %d: %zu points (%d recovered), ring %d of %d in the field "
      "(corners %d), rms %.4f px, bias %+.4f %+.4f px; interior %d rms %.4f px; wrong %d, "
      "max %.3f px\n",
      alpha, beta, corner, d.points.size(), d.n_recovered, s.ring, field, s.corners, s.ring_rms,
      s.ring_bias_u, s.ring_bias_v, s.interior, s.interior_rms, s.wrong, s.max);
  for (const auto& [id, X] : b.points) {
    Eigen::Vector2d uv;
    if (!on_ring(b, id) || !project(P, X, &uv) || uv.x() < kMarginPx || uv.y() < kMarginPx ||
        uv.x() > kSize - 1 - kMarginPx || uv.y() > kSize - 1 - kMarginPx)
      continue;
    bool got = false;
    for (const DetectedPoint& p : d.points) got |= p.id == id;
    if (!got) std::printf("  ring point %d at (%.1f, %.1f) not found\n", id, uv.x(), uv.y());
  }
  EXPECT_EQ(s.wrong, 0);
  ASSERT_GE(field, 20);  // the crop does show the ring
  // The ring test never accepts a T- or L-junction: every ring point is a recovered one.
  EXPECT_GE(d.n_recovered, s.ring);
  EXPECT_GE(s.ring, field * 8 / 10);
  EXPECT_EQ(s.corners, 1);
  EXPECT_LE(s.ring_rms, kMaxRingRmsPx);
  EXPECT_LE(std::abs(s.ring_bias_u), kMaxRingBiasPx);
  EXPECT_LE(std::abs(s.ring_bias_v), kMaxRingBiasPx);
  EXPECT_LE(s.interior_rms, kMaxInteriorRmsPx);
}

INSTANTIATE_TEST_SUITE_P(Views, RingRecovered,
                         ::testing::Values(std::make_tuple(0.0, 0.0, 0),
                                           std::make_tuple(30.0, 20.0, 0),
                                           std::make_tuple(-30.0, -45.0, 1),
                                           std::make_tuple(20.0, 0.0, 1)));

// A crossing whose centre the ring test cannot see (here painted over with the local
// background, as a blob or a defect would) is recovered from its neighbours' prediction.
TEST(InteriorRecovered, HiddenCentreIsRecoveredAtItsTruth) {
  const Board b = default_board();
  const Mat34 P = crop(default_carm().P(10, -20, 1000), 256, 256);
  const cv::Mat img = render_xray(b, P, options(7));
  const ViewDetection d0 = detect_view(img, b, DetectOptions());
  ASSERT_TRUE(d0.ok) << d0.reason;
  // Hide the centre of the ring-test points nearest the middle of the crop.
  cv::Mat hidden = img.clone();
  std::vector<int> ids;
  for (const DetectedPoint& p : d0.points) {
    if (std::hypot(p.u - 256, p.v - 256) > 90 || ids.size() >= 4) continue;
    // Level of the cells around it: the median of a ring of 7 px.
    std::vector<unsigned short> ring;
    for (int k = 0; k < 16; ++k) {
      const double t = 2 * M_PI * (k + 0.5) / 16;
      ring.push_back(
          img.at<unsigned short>(int(p.v + 7 * std::sin(t)), int(p.u + 7 * std::cos(t))));
    }
    std::nth_element(ring.begin(), ring.begin() + 8, ring.end());
    cv::circle(hidden, cv::Point(int(std::lround(p.u)), int(std::lround(p.v))), 4,
               cv::Scalar(ring[8]), cv::FILLED);
    ids.push_back(p.id);
  }
  ASSERT_EQ(ids.size(), 4u);
  const ViewDetection d = detect_view(hidden, b, DetectOptions());
  ASSERT_TRUE(d.ok) << d.reason;
  const Score s = score(d, b, P);
  EXPECT_EQ(s.wrong, 0);
  int back = 0;
  for (const DetectedPoint& p : d.points)
    for (int id : ids)
      if (p.id == id) {
        Eigen::Vector2d uv;
        project(P, b.points.at(id), &uv);
        const double e = std::hypot(p.u - uv.x(), p.v - uv.y());
        std::printf("hidden id %d recovered, error %.3f px\n", id, e);
        EXPECT_LE(e, 0.15);
        ++back;
      }
  EXPECT_GE(d.n_recovered, back);
  EXPECT_EQ(back, 4);
}

// No wire, no point: rendered without its outer ring of wire (the wires run from
// crossing 1 to crossing n-2), the board that the detector is told of still has it there;
// every prediction onto the missing ring must be refused.
TEST(MissingWire, NoPointWhereTheImageHasNoWire) {
  const Board b = default_board();
  Board inner = b;
  inner.wires.clear();
  const int R = b.grid.rows, C = b.grid.cols;
  for (int r = 1; r + 1 < R; ++r)
    inner.wires.push_back({b.crossing(r, 1), b.crossing(r, C - 2), 1.0});
  for (int c = 1; c + 1 < C; ++c)
    inner.wires.push_back({b.crossing(1, c), b.crossing(R - 2, c), 1.0});
  for (const auto& [alpha, corner] : {std::pair{0.0, 0}, {20.0, 1}}) {
    const Mat34 P =
        crop_at_corner(b, default_carm().P(alpha, 0, 1000), corner ? R - 1 : 0, corner ? C - 1 : 0);
    const ViewDetection d = detect_view(render_xray(inner, P, options(43)), b, DetectOptions());
    ASSERT_TRUE(d.ok) << d.reason;
    const Score s = score(d, b, P);
    EXPECT_EQ(s.wrong, 0);
    EXPECT_EQ(s.ring, 0);
    EXPECT_GE(s.interior, 100);
    std::printf("without the ring wires, view %.0f:0: %d interior points (%d recovered), ring %d\n",
                alpha, s.interior, d.n_recovered, s.ring);
  }
}

// Under an image intensifier (pincushion and S-distortion, circular field) the local
// homographies still predict the ring, and the dewarp then fits the recovered points too.
TEST(IntensifierRing, RecoveredPointsAreDewarpedToTheTruth) {
  const Board b = default_board();
  for (const auto& [alpha, beta] : {std::pair{0.0, 0.0}, {30.0, -20.0}}) {
    const Mat34 P = crop_at_corner(b, default_carm().P(alpha, beta, 1000), 0, 0);
    XrayOptions o = options(51);
    o.intensifier = intensifier_for_view(alpha, beta, kSize, kSize);
    const cv::Mat img = render_xray(b, P, o);
    DetectOptions opt;
    opt.dewarp = true;
    const ViewDetection d = detect_view(img, b, opt);
    ASSERT_TRUE(d.ok) << d.reason;
    const Score s = score(d, b, P);
    std::printf(
        "intensifier view %.0f:%.0f: %zu points (%d recovered), ring %d rms %.4f px, interior "
        "%d rms %.4f px, wrong %d, max %.3f px\n",
        alpha, beta, d.points.size(), d.n_recovered, s.ring, s.ring_rms, s.interior, s.interior_rms,
        s.wrong, s.max);
    EXPECT_EQ(s.wrong, 0);
    EXPECT_GE(s.ring, 10);
    // Measured 0.094 and 0.111 px (interior 0.062 and 0.077 px): the dewarp, fitted to a
    // corner of the field, is least accurate at its edge, where the ring is.
    EXPECT_LE(s.ring_rms, kMaxRingRmsDewarpedPx);
  }
}
