// The sub-pixel fits at the width the wires' own diameter implies, not the width that
// found the grid (search.hpp, fit_width_per_diameter): two full-size views of
// bench/detect/conditions.py (0.30 mm pixels, blur 0.8 px, 3000 quanta, 12 bits) where
// the fits at the search's width left a point more than 1 px off its true projection.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "board/board.hpp"
#include "detect/detect.hpp"
#include "sim/sim.hpp"
#include "xray_sim/xray_sim.hpp"

using namespace carm::fit;

namespace {

struct Condition {
  const char* name;
  double alpha, beta;  // the view
  int view_index;      // its place in conditions.py's 14 views (the renderer's noise seed)
  double wire_mm;
  WireProfile profile;
  double clutter;
};

struct Score {
  int n = 0, wrong = 0;
  double rms = 0, bias = 0;  // bias: |mean error vector|, what a fit cannot average away
};

// Against the renderer's P: wrong = nearer another id's projection than its own, or more
// than 1 px from its own (conditions.py's definition).
Score score(const ViewDetection& d, const Board& b, const Mat34& P) {
  Score s;
  double ss = 0, su = 0, sv = 0;
  for (const DetectedPoint& p : d.points) {
    Eigen::Vector2d own;
    EXPECT_TRUE(project(P, b.points.at(p.id), &own));
    const double e = std::hypot(p.u - own.x(), p.v - own.y());
    bool nearer_other = false;
    for (const auto& [id, X] : b.points) {
      Eigen::Vector2d uv;
      if (id != p.id && project(P, X, &uv) && std::hypot(p.u - uv.x(), p.v - uv.y()) < e)
        nearer_other = true;
    }
    if (nearer_other || e > 1.0) {
      ++s.wrong;
      continue;
    }
    ++s.n;
    ss += e * e;
    su += p.u - own.x();
    sv += p.v - own.y();
  }
  if (s.n) {
    s.rms = std::sqrt(ss / s.n);
    s.bias = std::hypot(su / s.n, sv / s.n);
  }
  return s;
}

// conditions.py's renderer settings (blur 0.8 px, 3000 quanta, 12 bits) for its view
// `view_index` (the noise seed carm-xray-sim --seed 1 gives that view).
XrayOptions conditions_options(const SimCarm& carm, int view_index, WireProfile profile) {
  XrayOptions o;
  o.width = carm.width;
  o.height = carm.height;
  o.supersample = 2;
  o.photons = 3000;
  o.focal_blur_px = 0;
  o.detector_blur_px = 0.8;
  o.bits = 12;
  o.seed = 1 * 1000003u + std::uint64_t(view_index);
  o.wire_profile = profile;
  return o;
}

class FitWidth : public ::testing::TestWithParam<Condition> {};

TEST_P(FitWidth, NoPointOffAndSmallBias) {
  const Condition& c = GetParam();
  SimCarm carm = default_carm();
  carm.pixel_pitch_mm = 0.30;
  const Mat34 P = carm.P(c.alpha, c.beta, 1000);
  Board b = default_board();
  for (BoardWire& w : b.wires) w.width_mm = c.wire_mm;
  XrayOptions o = conditions_options(carm, c.view_index, c.profile);
  o.clutter = c.clutter;
  o.clutter_bars = false;
  const ViewDetection d = detect_view(render_xray(b, P, o), b, DetectOptions());
  ASSERT_TRUE(d.ok) << d.reason;
  const Score s = score(d, b, P);
  std::printf("%s: %d points, wrong %d, rms %.4f px, bias %.4f px, wire %.2f px, fitted at "
              "%.2f px\n",
              c.name, s.n, s.wrong, s.rms, s.bias, d.wire_diameter_px, d.wire_width_px);
  // Measured, fitted at the search's width (2.85, 2.78 px) -> at 0.85 D (3.82, 3.11 px):
  // clutter 1 wrong, rms 0.089 -> 0 wrong, rms 0.055, bias 0.003 px; 4 px round 1 wrong,
  // bias 0.010 -> 0 wrong, 0.0015 px.
  EXPECT_EQ(s.wrong, 0);
  EXPECT_LT(s.rms, 0.08);
  EXPECT_LT(s.bias, 0.015);
  EXPECT_GT(s.n, 400);
  // The fits ran at the width the wires imply (0.85 D at these views' CNR of about 2.5).
  EXPECT_NEAR(d.wire_width_px / d.wire_diameter_px, 0.85, 0.85 * 0.05);
}

INSTANTIATE_TEST_SUITE_P(
    Conditions, FitWidth,
    ::testing::Values(Condition{"clutter 0.5 smooth, view 0:0", 0, 0, 0, 1.0, WireProfile::Flat, 0.5},
                      Condition{"4 px round, view 0:-45", 0, -45, 1, 0.871, WireProfile::Round, 0}),
    [](const ::testing::TestParamInfo<Condition>& i) {
      return std::string(i.index == 0 ? "SmoothClutter" : "RoundWires4px");
    });

// 2 px round wires (0.58 mm at 0.4 mm pixels, blur 0.8 px, 3000 quanta: conditions.py's
// "width 2 px round" row, view 0:0). The grid is found only at a filter about twice the
// wires' width (at their own width the noise hides the crossings); the second pass at the
// measured diameter found nothing and used to discard that grid, so every view was refused.
TEST(FitWidth, ThinRoundWiresKeepTheGridTheWiderFilterFound) {
  SimCarm carm = default_carm();
  carm.pixel_pitch_mm = 0.40;
  const Mat34 P = carm.P(0, 0, 1000);
  Board b = default_board();
  for (BoardWire& w : b.wires) w.width_mm = 0.58;
  const XrayOptions o = conditions_options(carm, 0, WireProfile::Round);
  const ViewDetection d = detect_view(render_xray(b, P, o), b, DetectOptions());
  ASSERT_TRUE(d.ok) << d.reason;
  const Score s = score(d, b, P);
  std::printf(
      "2 px round: %d points, wrong %d, rms %.4f px, bias %.4f px, wire %.2f px, fitted "
      "at %.2f px\n",
      s.n, s.wrong, s.rms, s.bias, d.wire_diameter_px, d.wire_width_px);
  EXPECT_EQ(s.wrong, 0);
  EXPECT_GT(s.n, 500);
  EXPECT_LT(s.rms, 0.12);
  EXPECT_LT(s.bias, 0.02);
  // The measured diameter is the blurred profile's FWHM: 2 px (0.58 mm, magnification 1.38 at
  // SID 1000, 0.4 mm pixels) with the 0.8 px blur, not the ~4.9 px filter that found the grid.
  EXPECT_NEAR(d.wire_diameter_px, std::hypot(0.58 * 1.38 / 0.40, 2.3548 * 0.8), 0.4);
}

}  // namespace
