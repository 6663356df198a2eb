// initialize() on degenerate views: a view whose points coincide or lie on one line is
// skipped and named (index, angles, SID, image), and the rest still gives a start; the
// physics checks (init/input_checks.hpp) are off by default and on when asked.
#include <gtest/gtest.h>

#include <string>

#include "init/initialize.hpp"
#include "init/input_checks.hpp"
#include "synth.hpp"

namespace carm::fit {
namespace {

constexpr double kSid = 1200.0;

bool noted(const InitResult& r, const std::string& part) {
  for (const std::string& n : r.notes)
    if (n.find(part) != std::string::npos) return true;
  return false;
}

TEST(InitializeDegenerate, CollinearAndCoincidentViewsAreSkippedAndNamed) {
  Dataset d = test::synth_dataset(test::make_carm(21), test::paper_grid(), kSid, 0.1, 2101);
  for (std::size_t i = 0; i < d.views[2].points.size(); ++i)
    d.views[2].points[i].u = 300 + double(i), d.views[2].points[i].v = 100;
  for (ImagePoint& p : d.views[9].points) p.u = 512, p.v = 512;
  d.views[9].image = "v09.dcm";
  const InitResult r = initialize(d, kSid);
  EXPECT_EQ(r.skipped_degenerate, (std::vector<int>{2, 9}));
  EXPECT_EQ(r.views.size(), d.views.size() - 2);
  EXPECT_TRUE(noted(r, "views[2] (alpha -30.00 deg, beta -20.00 deg, SID 1200.0 mm) skipped as "
                       "degenerate: its"));
  EXPECT_TRUE(noted(r, "lie on one line"));
  EXPECT_TRUE(noted(r, "image v09.dcm) skipped as degenerate: all"));
  EXPECT_TRUE(noted(r, "of one pixel"));
}

TEST(InitializeDegenerate, APhantomRowSeenAloneIsDegenerate) {
  Dataset d = test::synth_dataset(test::make_carm(22), test::paper_grid(), kSid, 0.1, 2201);
  std::vector<ImagePoint> row;
  for (const ImagePoint& p : d.views[4].points)
    if (std::abs(d.phantom.at(p.id).y()) < 1e-9) row.push_back(p);
  ASSERT_GE(row.size(), 8u);
  d.views[4].points = row;
  EXPECT_NE(degenerate_view_reason(d, 4), "");
  EXPECT_EQ(degenerate_view_reason(d, 5), "");
}

TEST(InitializeDegenerate, PhysicsChecksOnlyWhenAsked) {
  Dataset d = test::synth_dataset(test::make_carm(23), test::paper_grid(), kSid, 0.1, 2301);
  for (DatasetView& v : d.views) std::swap(v.alpha_deg, v.beta_deg);
  InitOptions on;
  on.physics_checks = true;
  EXPECT_THROW(initialize(d, kSid, on), ImplausibleInputError);
  on.physics_as_notes = true;
  const InitResult r = initialize(d, kSid, on);
  EXPECT_TRUE(noted(r, "accepted by --accept-poor-fit: the rotations between views"));
}

}  // namespace
}  // namespace carm::fit
