// edge_rejection_note (fitter/calib/rejection_pattern.cpp): rejections clustered at the
// image edge are named as distortion; rejections spread over the image, or too few, are not.
#include "calib/fit_finish.hpp"

#include <gtest/gtest.h>

namespace carm::fit {
namespace {

// A 21 x 21 grid of points over a 1000 x 1000 image, one view.
ChainData grid_points() {
  ChainData d;
  ChainView v;
  for (int i = 0; i <= 20; ++i)
    for (int j = 0; j <= 20; ++j) {
      d.X.emplace_back(i, j, 0);
      d.uv.emplace_back(50.0 * i, 50.0 * j);
      d.point_id.push_back(static_cast<int>(d.X.size()));
    }
  v.end = static_cast<int>(d.X.size());
  d.views.push_back(v);
  return d;
}

TEST(EdgeRejection, RejectionsAtTheCornersAreNamedAsDistortion) {
  const ChainData d = grid_points();
  std::vector<bool> active(d.uv.size(), true);
  int n = 0;
  for (std::size_t i = 0; i < d.uv.size(); ++i)
    if ((d.uv[i] - Eigen::Vector2d(500, 500)).norm() > 600) {
      active[i] = false;  // the corners, beyond 0.85 of the half-diagonal
      ++n;
    }
  ASSERT_GE(n, kEdgeMinRejections);
  const std::string note = edge_rejection_note(d, active, 1001, 1001);
  EXPECT_NE(note.find("image edge"), std::string::npos) << note;
  EXPECT_NE(note.find("--dewarp"), std::string::npos) << note;
}

TEST(EdgeRejection, SpreadOrFewRejectionsSayNothing) {
  const ChainData d = grid_points();
  std::vector<bool> spread(d.uv.size(), true);
  for (std::size_t i = 0; i < d.uv.size(); i += 7) spread[i] = false;  // every 7th point
  EXPECT_EQ(edge_rejection_note(d, spread, 1001, 1001), "");
  std::vector<bool> few(d.uv.size(), true);
  few[0] = few[20] = few[420] = false;  // three corners only
  EXPECT_EQ(edge_rejection_note(d, few, 1001, 1001), "");
  // The image size unknown: the points' extent stands for it, the same verdicts.
  std::vector<bool> corners(d.uv.size(), true);
  for (std::size_t i = 0; i < d.uv.size(); ++i)
    if ((d.uv[i] - Eigen::Vector2d(500, 500)).norm() > 600) corners[i] = false;
  EXPECT_NE(edge_rejection_note(d, corners, 0, 0), "");
  EXPECT_EQ(edge_rejection_note(d, spread, 0, 0), "");
}

}  // namespace
}  // namespace carm::fit
