// match_beads_3d against tools/sim's true cameras: every returned label must be the bead
// that made the blob, over many views with noise, drops, spurious and merged blobs, partial
// and mirrored views; symmetric phantoms must be refused.
#include <gtest/gtest.h>

#include <cstdio>

#include "bead_views.hpp"
#include "board/bead_volume.hpp"
#include "detect/bead_match3d.hpp"
#include "init/readout_checks.hpp"
#include "sim/sim.hpp"

namespace carm::fit {
namespace {

using testing::BeadPerturb;
using testing::BeadView;
using testing::hint_of;
using testing::synth_bead_view;

// Wrong = a label whose blob was made by another bead, by no bead, or by a merged pair.
int wrong_labels(const BeadMatch3d& m, const BeadView& v) {
  int wrong = 0;
  for (const BeadLabel& l : m.labels) wrong += v.truth[l.blob] != l.bead_id;
  return wrong;
}

// The main claim: over many perturbed views no label is wrong, and most views are labelled.
TEST(BeadMatch3d, EveryLabelIsRightOverManyPerturbedViews) {
  const BeadPhantom ph = default_volume_phantom();
  SimRng rng(2027);
  struct Case {
    const char* name;
    BeadPerturb pp;
    double min_labelled;  // fraction of views with both anchors that must be labelled
  };
  std::vector<Case> cases(6);
  cases[0] = {"clean 0.05 px", {}, 1.0};
  cases[0].pp.noise_px = 0.05;
  cases[1] = {"0.2 px, 30 % dropped", {}, 0.9};
  cases[1].pp.noise_px = 0.2, cases[1].pp.drop = 0.3;
  cases[2] = {"4 spurious blobs", {}, 0.95};
  cases[2].pp.spurious = 4;
  cases[3] = {"2 merged beads", {}, 0.95};
  cases[3].pp.merged = 2;
  cases[4] = {"partial: 60 % window", {}, 0.6};
  cases[4].pp.crop = 0.6;
  cases[5] = {"all at once", {}, 0.6};
  cases[5].pp.noise_px = 0.15, cases[5].pp.drop = 0.15, cases[5].pp.spurious = 3,
  cases[5].pp.merged = 1, cases[5].pp.crop = 0.75;
  for (const Case& c : cases) {
    int views = 0, with_anchors = 0, labelled = 0, wrong = 0, labels = 0, merged_labelled = 0;
    for (int i = 0; i < 60; ++i) {
      const SimCarm carm = i % 3 == 0 ? default_carm() : random_carm(std::uint64_t(100 + i));
      const double a = rng.uniform(-40, 40), b = rng.uniform(-50, 50), sid = rng.uniform(900, 1200);
      const BeadView v = synth_bead_view(carm, a, b, sid, ph, c.pp, rng);
      const BeadMatch3d m = match_beads_3d(v.blobs, ph, hint_of(carm, sid));
      ++views;
      with_anchors += v.anchors_in;
      if (!m.ok) {
        EXPECT_TRUE(m.labels.empty());
        EXPECT_FALSE(m.reason.empty());
        continue;
      }
      ++labelled;
      EXPECT_FALSE(m.mirrored);
      const int w = wrong_labels(m, v);
      wrong += w;
      labels += int(m.labels.size());
      for (const BeadLabel& l : m.labels) merged_labelled += v.truth[l.blob] == testing::kMerged;
      EXPECT_EQ(w, 0) << c.name << " view " << i << " (" << a << ", " << b << ")";
      EXPECT_LE(m.rms_px, 4 * c.pp.noise_px + 0.05);
      EXPECT_EQ(m.margin, m.inliers - m.runner_up);
    }
    std::printf("%-22s %d views, %d with both anchors, %d labelled, %d labels, %d wrong\n", c.name,
                views, with_anchors, labelled, labels, wrong);
    EXPECT_EQ(wrong, 0) << c.name;
    EXPECT_EQ(merged_labelled, 0) << c.name;
    EXPECT_GE(labelled, c.min_labelled * with_anchors) << c.name;
  }
}

TEST(BeadMatch3d, MirroredReadOutIsLabelledFlaggedAndSeenByTheReadOutCheck) {
  const BeadPhantom ph = default_volume_phantom();
  const SimCarm carm = default_carm();
  SimRng rng(7);
  BeadPerturb pp;
  pp.mirror = true;
  Dataset data;
  data.width = carm.width, data.height = carm.height, data.pixel_spacing_mm = carm.pixel_pitch_mm;
  for (const Bead& b : ph.beads) data.phantom[b.id] = b.position_mm;
  std::vector<int> idx;
  for (const Orientation& o : paper_grid()) {
    const BeadView v = synth_bead_view(carm, o.alpha_deg, o.beta_deg, 1000, ph, pp, rng);
    const BeadMatch3d m = match_beads_3d(v.blobs, ph, hint_of(carm, 1000));
    ASSERT_TRUE(m.ok) << m.reason;
    EXPECT_TRUE(m.mirrored);
    EXPECT_EQ(wrong_labels(m, v), 0);
    DatasetView dv;
    dv.alpha_deg = o.alpha_deg, dv.beta_deg = o.beta_deg, dv.sid_mm = 1000;
    for (const BeadLabel& l : m.labels) dv.points.push_back({l.bead_id, v.blobs[l.blob].u, v.blobs[l.blob].v});
    idx.push_back(int(data.views.size()));
    data.views.push_back(dv);
  }
  const ReadoutOrientation r = judge_readout_orientation(data, idx);
  EXPECT_EQ(r.mirrored.size(), idx.size());
  EXPECT_TRUE(r.proper.empty());
}

// Two phantoms with a symmetry, so that two labellings explain every view equally.
BeadPhantom symmetric_phantom(bool mirror_x) {
  const BeadPhantom base = default_volume_phantom();
  BeadPhantom ph;
  ph.name = mirror_x ? "mirror-symmetric" : "two-fold";
  ph.layout = BeadLayout::Volume;
  auto add = [&](const Vec3& x, double d, bool anchor) {
    Bead b;
    b.id = int(ph.beads.size()), b.position_mm = x, b.diameter_mm = d, b.anchor = anchor;
    ph.beads.push_back(b);
  };
  if (mirror_x) {  // anchors on the plane x = 0, told apart by size
    add(Vec3(0, 68, 11), 6, true);
    add(Vec3(0, -60, -24), 4, true);
  } else {  // two anchors alike, swapped by the rotation
    add(Vec3(-27, 68, 11), 6, true);
    add(Vec3(27, -68, 11), 6, true);
  }
  for (int k = 2; k < 10; ++k) {
    const Vec3 p = base.beads[k].position_mm;
    add(p, 2, false);
    add(mirror_x ? Vec3(-p.x(), p.y(), p.z()) : Vec3(-p.x(), -p.y(), p.z()), 2, false);
  }
  return ph;
}

TEST(BeadMatch3d, SymmetricPhantomsAreRefusedNeverLabelled) {
  for (bool mirror_x : {false, true}) {
    const BeadPhantom ph = symmetric_phantom(mirror_x);
    SimRng rng(11);
    int ambiguous = 0, views = 0;
    for (const Orientation& o : paper_grid()) {
      const SimCarm carm = default_carm();
      BeadPerturb pp;
      const BeadView v = synth_bead_view(carm, o.alpha_deg, o.beta_deg, 1000, ph, pp, rng);
      const BeadMatch3d m = match_beads_3d(v.blobs, ph, hint_of(carm, 1000));
      ++views;
      EXPECT_FALSE(m.ok) << ph.name << " (" << o.alpha_deg << ", " << o.beta_deg << ") labelled";
      ambiguous += m.reason.rfind("ambiguous", 0) == 0;
    }
    std::printf("%s: %d of %d views refused as ambiguous\n", ph.name.c_str(), ambiguous, views);
    EXPECT_GE(ambiguous, views * 9 / 10) << ph.name;
  }
  // Without mirrored hypotheses a mirror-symmetric phantom is no longer ambiguous in a
  // proper read-out (its mirror image needs a mirrored camera): labelled, and right.
  const BeadPhantom ph = symmetric_phantom(true);
  const SimCarm carm = default_carm();
  SimRng rng(12);
  BeadMatch3dOptions opt;
  opt.try_mirrored = false;
  int labelled = 0;
  for (const Orientation& o : paper_grid()) {
    const BeadView v = synth_bead_view(carm, o.alpha_deg, o.beta_deg, 1000, ph, {}, rng);
    const BeadMatch3d m = match_beads_3d(v.blobs, ph, hint_of(carm, 1000), opt);
    if (!m.ok) continue;
    ++labelled;
    EXPECT_EQ(wrong_labels(m, v), 0);
  }
  EXPECT_GE(labelled, 50);
}

TEST(BeadMatch3d, TooFewBeadsOrNoAnchorsAreRefusedWithAReason) {
  const BeadPhantom ph = default_volume_phantom();
  const SimCarm carm = default_carm();
  SimRng rng(5);
  const BeadView full = synth_bead_view(carm, 10, -20, 1000, ph, {}, rng);
  // Anchors gone: the two largest blobs removed.
  std::vector<Blob> no_anchor;
  for (std::size_t i = 0; i < full.blobs.size(); ++i)
    if (full.truth[i] >= 2) no_anchor.push_back(full.blobs[i]);
  BeadMatch3d m = match_beads_3d(no_anchor, ph, hint_of(carm, 1000));
  EXPECT_FALSE(m.ok);
  EXPECT_EQ(m.reason.rfind("anchor beads not found", 0), 0u) << m.reason;
  // Both anchors and five small beads: fewer than min_labels.
  std::vector<Blob> few;
  for (std::size_t i = 0; i < full.blobs.size(); ++i)
    if (full.truth[i] < 7) few.push_back(full.blobs[i]);
  m = match_beads_3d(few, ph, hint_of(carm, 1000));
  EXPECT_FALSE(m.ok);
  EXPECT_NE(m.reason.find("fewer than"), std::string::npos) << m.reason;
  // A wrong SID (by a factor 1.6): a phantom this small against its distance lets depth
  // trade against f, so the view may still be labelled; if it is, every label is right.
  m = match_beads_3d(full.blobs, ph, hint_of(carm, 1600));
  if (m.ok) {
    EXPECT_EQ(wrong_labels(m, full), 0);
  }
  // Bad options and phantoms are errors, not refusals.
  BeadMatch3dOptions bad;
  bad.gate_px = -1;
  EXPECT_THROW(match_beads_3d(full.blobs, ph, hint_of(carm, 1000), bad), std::invalid_argument);
  BeadPhantom plate = ph;
  plate.layout = BeadLayout::Plate;
  EXPECT_THROW(match_beads_3d(full.blobs, plate, hint_of(carm, 1000)), std::invalid_argument);
}

}  // namespace
}  // namespace carm::fit
