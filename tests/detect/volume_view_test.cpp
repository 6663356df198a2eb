// detect_volume_view on images rendered by tools/xray_sim (render_beads) through the
// simulator's true cameras: every label right, the centres against the true projections
// of the bead centres, a mirrored read-out labelled and flagged, and a view whose anchor is
// hidden refused.
#include <gtest/gtest.h>

#include <cstdio>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "bead_views.hpp"
#include "board/bead_volume.hpp"
#include "detect/volume_view.hpp"
#include "sim/sim.hpp"
#include "xray_sim/beads_render.hpp"

namespace carm::fit {
namespace {

using testing::hint_of;

TEST(VolumeView, RenderedViewsAreLabelledRightAndCentredOnTheTruth) {
  const BeadPhantom ph = default_volume_phantom();
  const SimCarm carm = default_carm();
  XrayOptions xo;
  xo.supersample = 2;
  const Orientation views[] = {{0, 0}, {30, 20}, {-30, -45}, {20, -30}, {-10, 30}, {30, 45}};
  int labelled = 0, points = 0;
  double su = 0, sv = 0, ss = 0;
  for (const Orientation& o : views) {
    const Mat34 P = carm.P(o.alpha_deg, o.beta_deg, 1000);
    xo.seed = std::uint64_t(7 + labelled);
    const cv::Mat img = render_beads(ph, P, xo);
    for (bool mirror : {false, true}) {
      cv::Mat im = img;
      if (mirror) cv::flip(img, im, 1);
      const VolumeViewDetection d = detect_volume_view(im, ph, hint_of(carm, 1000), {});
      if (!d.view.ok) {
        std::printf("(%g, %g)%s refused: %s\n", o.alpha_deg, o.beta_deg, mirror ? " mirrored" : "",
                    d.view.reason.c_str());
        continue;
      }
      EXPECT_EQ(d.match.mirrored, mirror);
      ++labelled;
      for (const DetectedPoint& p : d.view.points) {
        Eigen::Vector2d t;
        ASSERT_TRUE(project(P, ph.beads[p.id].position_mm, &t));
        if (mirror) t.x() = carm.width - 1 - t.x();
        const double eu = p.u - t.x(), ev = p.v - t.y();
        // A wrong label lands on another bead, tens of pixels away (the design's smallest
        // gap between two beads' images is 12 px).
        EXPECT_LT(std::hypot(eu, ev), 0.5) << "bead " << p.id << " at (" << o.alpha_deg << ", "
                                           << o.beta_deg << ")";
        su += eu, sv += ev, ss += eu * eu + ev * ev, ++points;
      }
    }
  }
  const double bu = su / points, bv = sv / points, rms = std::sqrt(ss / (2.0 * points));
  std::printf("rendered: %d of 12 views labelled, %d points, bias (%.4f, %.4f) px, rms %.4f px\n",
              labelled, points, bu, bv, rms);
  EXPECT_GE(labelled, 11);
  EXPECT_LT(std::hypot(bu, bv), 0.05);  // issue 12's targets: bias <= 0.05 px, rms <= 0.1 px
  EXPECT_LT(rms, 0.1);
}

TEST(VolumeView, AHiddenAnchorIsRefusedByName) {
  const BeadPhantom ph = default_volume_phantom();
  const SimCarm carm = default_carm();
  const Mat34 P = carm.P(10, -20, 1000);
  XrayOptions xo;
  xo.supersample = 1;
  cv::Mat img = render_beads(ph, P, xo);
  // The 6 mm anchor (id 0) painted over with the level of the ring around it, as if
  // something opaque-free but flat covered it: the other 17 beads are still there.
  Eigen::Vector2d a;
  ASSERT_TRUE(project(P, ph.beads[0].position_mm, &a));
  const int r = 20;
  std::vector<double> ring;
  for (int dy = -r - 3; dy <= r + 3; ++dy)
    for (int dx = -r - 3; dx <= r + 3; ++dx)
      if (std::hypot(dx, dy) > r && std::hypot(dx, dy) <= r + 3)
        ring.push_back(img.at<std::uint16_t>(int(a.y()) + dy, int(a.x()) + dx));
  std::nth_element(ring.begin(), ring.begin() + ring.size() / 2, ring.end());
  cv::circle(img, cv::Point(int(a.x()), int(a.y())), r, cv::Scalar(ring[ring.size() / 2]), -1);
  const VolumeViewDetection d = detect_volume_view(img, ph, hint_of(carm, 1000), {});
  EXPECT_FALSE(d.view.ok);
  EXPECT_TRUE(d.view.points.empty());
  EXPECT_GE(d.blobs.blobs.size(), 15u);
  EXPECT_EQ(d.view.reason.rfind("anchor beads not found", 0), 0u) << d.view.reason;
}

}  // namespace
}  // namespace carm::fit
