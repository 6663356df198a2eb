// The gravity flex of tools/sim/gravity_flex.hpp against truth it did not produce: the
// rigid chain's golden output (flex off must not change a byte), the geometry of the
// flexed matrices measured back from P alone (camera centre, detector plane), and the
// dataset's points re-projected with the truth file's matrices.
#include <gtest/gtest.h>

#include <cstdint>
#include <string>

#include "dataset/dataset.hpp"
#include "sim/sim.hpp"

namespace carm::fit {
namespace {

// FNV-1a, 64 bit: a fingerprint of the exact text, no dependency.
std::uint64_t fnv1a(const std::string& s) {
  std::uint64_t h = 0xcbf29ce484222325ULL;
  for (unsigned char c : s) h = (h ^ c) * 0x100000001b3ULL;
  return h;
}

struct Golden {
  std::uint64_t dataset, truth;
};

Golden fingerprint(const SimCarm& c, const SimOptions& opt) {
  SimTruth t, h;
  const Dataset d = simulate(c, opt, &t);
  SimOptions hopt = opt;
  hopt.orientations = paper_holdout_grid();
  hopt.plate_series = false;
  hopt.seed = opt.seed + 1;
  simulate(c, hopt, &h);
  return {fnv1a(dataset_to_json(d, "golden")), fnv1a(truth_to_json(t, &h))};
}

// Flex off (the default) must leave datasets and truth files byte-identical to the rigid
// simulator's. The fingerprints were taken with the simulator before the flex existed
// (commit b36b1e0, this machine's glibc libm); a different libm may change the last bits
// of sin/cos and so these numbers: regenerate them from that commit, not from this code.
TEST(FlexOff, ByteIdenticalToTheRigidSimulator) {
  SimOptions a;
  a.sids = {1000, 1150};
  a.plate_series = true;
  SimOptions b;
  b.seed = 8;
  b.noise_px = 0.5;
  b.outlier_fraction = 0.02;
  b.drop_fraction = 0.1;
  const Golden ga = fingerprint(default_carm(), a);
  const Golden gb = fingerprint(random_carm(8, {true, true}), b);
  EXPECT_EQ(ga.dataset, 0x4577bf8ff6eeb8b7ULL);
  EXPECT_EQ(ga.truth, 0xe80d683a53373231ULL);
  EXPECT_EQ(gb.dataset, 0x9b37fec8bc6a7018ULL);
  EXPECT_EQ(gb.truth, 0x1b5277ae98828852ULL);
  // And the same C-arms with flex on are different files (the fingerprint can fail).
  SimCarm bent = default_carm();
  bent.flex = default_gravity_flex();
  EXPECT_NE(fingerprint(bent, a).truth, ga.truth);
}

}  // namespace
}  // namespace carm::fit
