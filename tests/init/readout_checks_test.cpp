// Mirrored read-outs and views that share a read-out but not their points (issue 12, items
// 5 and 6), against the in-test generator's known geometry: the truth is how the images
// were made (flipped or not, angles kept or zeroed), never what the check computes.
#include <gtest/gtest.h>

#include <string>

#include "init/initialize.hpp"
#include "init/input_checks.hpp"
#include "init/readout_checks.hpp"
#include "synth.hpp"

namespace carm::fit {
namespace {

constexpr double kSid = 1200.0;  // f 3000 px x 0.4 mm, the generator's C-arm

Dataset beads(std::uint64_t seed, double noise_px = 0.3) {
  return test::synth_dataset(test::make_carm(seed), test::paper_grid(), kSid, noise_px, seed + 7,
                             test::bead_volume());
}

std::vector<int> all_views(const Dataset& d) {
  std::vector<int> v;
  for (int j = 0; j < int(d.views.size()); ++j) v.push_back(j);
  return v;
}

void flip_u(DatasetView* v, int width) {
  for (ImagePoint& p : v->points) p.u = width - 1 - p.u;
}
void flip_v(DatasetView* v, int height) {
  for (ImagePoint& p : v->points) p.v = height - 1 - p.v;
}

InitOptions checked() {
  InitOptions o;
  o.physics_checks = true;
  return o;
}

std::string refusal(const Dataset& d) {
  try {
    initialize(d, kSid, checked());
  } catch (const ImplausibleInputError& e) {
    return e.what();
  }
  return "accepted";
}

bool noted(const InitResult& r, const std::string& part) {
  for (const std::string& n : r.notes)
    if (n.find(part) != std::string::npos) return true;
  return false;
}

TEST(ReadoutOrientation, ProperViewsOfA3dPhantomAreAllJudgedProper) {
  for (std::uint64_t seed : {31u, 32u, 33u}) {
    const Dataset d = beads(seed);
    const ReadoutOrientation r = judge_readout_orientation(d, all_views(d));
    EXPECT_EQ(r.proper.size(), d.views.size()) << "seed " << seed;
    EXPECT_TRUE(r.mirrored.empty()) << "seed " << seed;
    const InitResult ir = initialize(d, kSid, checked());
    EXPECT_TRUE(noted(ir, "read-out: " + std::to_string(d.views.size()) + " of " +
                              std::to_string(d.views.size()) + " views judged, 0 mirrored"));
  }
}

TEST(ReadoutOrientation, LeftRightOrUpDownMirroredImagesAreRefusedAndNamed) {
  for (int axis = 0; axis < 2; ++axis) {
    Dataset d = beads(34);
    for (DatasetView& v : d.views) axis == 0 ? flip_u(&v, d.width) : flip_v(&v, d.height);
    const ReadoutOrientation r = judge_readout_orientation(d, all_views(d));
    EXPECT_EQ(r.mirrored.size(), d.views.size()) << "axis " << axis;
    const std::string e = refusal(d);
    EXPECT_EQ(e.rfind("the image read-out is mirrored (left-right or up-down)", 0), 0u) << e;
    EXPECT_NE(e.find("negative in all " + std::to_string(d.views.size()) + " views"), std::string::npos) << e;
    EXPECT_NE(e.find("flip the images left-right"), std::string::npos) << e;
  }
}

TEST(ReadoutOrientation, BothAxesFlippedIsAHalfTurnNotAMirror) {
  Dataset d = beads(35);
  for (DatasetView& v : d.views) {
    flip_u(&v, d.width);
    flip_v(&v, d.height);
  }
  const ReadoutOrientation r = judge_readout_orientation(d, all_views(d));
  EXPECT_EQ(r.proper.size(), d.views.size());
  EXPECT_TRUE(r.mirrored.empty());
}

TEST(ReadoutOrientation, AFewFlippedViewsAreNamedAsMixed) {
  Dataset d = beads(36);
  for (int j : {4, 17, 30}) flip_u(&d.views[j], d.width);
  const ReadoutOrientation r = judge_readout_orientation(d, all_views(d));
  EXPECT_EQ(r.mirrored, (std::vector<int>{4, 17, 30}));
  const std::string e = refusal(d);
  EXPECT_EQ(e.rfind("some images are mirrored and others not", 0), 0u) << e;
  EXPECT_NE(e.find("negative in 3 of " + std::to_string(d.views.size())), std::string::npos) << e;
  EXPECT_NE(e.find(describe_view(d, 4)), std::string::npos) << e;
}

TEST(ReadoutOrientation, AcceptPoorFitKeepsTheFindingAsANote) {
  Dataset d = beads(37);
  for (DatasetView& v : d.views) flip_u(&v, d.width);
  std::vector<std::string> notes;
  check_readout_orientation(d, all_views(d), true, &notes);
  ASSERT_EQ(notes.size(), 1u);
  EXPECT_EQ(notes[0].rfind("accepted by --accept-poor-fit: the image read-out is mirrored", 0), 0u);
}

// The limit the docs state: a mirrored board image is the board seen from its other side.
TEST(ReadoutOrientation, APlanarBoardCannotTellAndSaysSo) {
  Dataset d = test::synth_dataset(test::make_carm(38), test::paper_grid(), kSid, 0.1, 3801);
  for (DatasetView& v : d.views) flip_u(&v, d.width);
  std::vector<std::string> notes;
  EXPECT_EQ(check_readout_orientation(d, all_views(d), false, &notes),
            "read-out: planar phantom, a mirrored image cannot be told (not judged)");
  EXPECT_TRUE(notes.empty());
  EXPECT_EQ(judge_readout_orientation(d, all_views(d)).mirrored.size(), 0u);  // every view too flat
}

// --- Views with the same read-out ---------------------------------------------------------

TEST(SameReadout, RepeatedOrientationsWithNoiseAgree) {
  test::Grid g = test::paper_grid();
  g.push_back({10, 20});  // imaged twice more, independent noise
  g.push_back({10, 20});
  const Dataset d = test::synth_dataset(test::make_carm(41), g, kSid, 0.5, 4101);
  std::vector<std::string> notes;
  EXPECT_EQ(check_same_readout_views(d, all_views(d), 3000, false, &notes),
            "same read-out: 3 view pairs, 0 disagree");
  EXPECT_NO_THROW(initialize(d, kSid, checked()));
}

TEST(SameReadout, ViewsWhoseAnglesWereLostAreRefusedNamingTheCause) {
  Dataset d = test::synth_dataset(test::make_carm(42), test::paper_grid(), kSid, 0.3, 4201);
  // Five views exported with empty angle tags that a script read as 0.
  for (int j : {3, 11, 19, 27, 44}) d.views[j].alpha_deg = d.views[j].beta_deg = 0;
  const std::string e = refusal(d);
  EXPECT_NE(e.find("pairs of views with the same read-out (alpha, beta, SID) image the standing "
                   "phantom differently"),
            std::string::npos)
      << e;
  EXPECT_NE(e.find("the angles are likely missing"), std::string::npos) << e;
}

}  // namespace
}  // namespace carm::fit
