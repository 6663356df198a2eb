// The search skips a polarity whose ridges do not stand above the noise (search.hpp,
// kMinRidgeOverNoise): pure noise is refused at once, a low-dose board is still searched.
#include <gtest/gtest.h>

#include <cstdio>
#include <opencv2/core.hpp>

#include "board/board.hpp"
#include "crop_views.hpp"
#include "detect/detect.hpp"
#include "detect/scale.hpp"
#include "detect/search.hpp"
#include "sim/sim.hpp"
#include "xray_sim/xray_sim.hpp"

using namespace carm::fit;

TEST(RidgeOverNoise, PureNoiseIsRefusedWithoutASearch) {
  cv::Mat noise(1024, 1024, CV_32F);
  cv::RNG rng(7);  // another stream than the detector's own noise reference
  rng.fill(noise, cv::RNG::NORMAL, 2000.0, 40.0);
  const detail::WireScale s = detail::estimate_wire_scale(noise);
  EXPECT_LT(s.over_noise_dark, 0.1);
  EXPECT_LT(s.over_noise_bright, 0.1);
  const ViewDetection d = detect_view(noise, default_board(), DetectOptions());
  EXPECT_FALSE(d.ok);
  EXPECT_NE(d.reason.find("no wire-like ridges above the noise"), std::string::npos) << d.reason;
}

TEST(RidgeOverNoise, LowDoseBoardStandsWellAboveTheThreshold) {
  const Board b = default_board();
  const Mat34 P = test::centre_crop(default_carm().P(10, -20, 1000));
  XrayOptions o = test::crop_options(3);
  o.photons = 300;  // the lowest dose of bench/detect/conditions.py
  cv::Mat img;
  render_xray(b, P, o).convertTo(img, CV_32F);
  const detail::WireScale s = detail::estimate_wire_scale(img);
  std::printf("300 quanta: ridge over noise dark %.2f, bright %.2f\n", s.over_noise_dark,
              s.over_noise_bright);
  // Measured 3.5 here (5.3 - 7.5 on the sweep's 300-quanta views); the wires are dark.
  EXPECT_GT(s.over_noise_dark, 4 * detail::kMinRidgeOverNoise);
  EXPECT_GT(s.over_noise_dark, s.over_noise_bright);
}
