// The flex model on the simulator's gantry that bends under gravity (docs/simulator.md),
// against the rigid models on the same data, in one run: the synthetic targets
// (bench/RESULTS.md, "Flex"). Each figure: mean over the paper's held-out orientations
// (section 4.2) of each view's mean px on the truth lattice, and the largest point error.
#include "calib/calibrate.hpp"
#include "sim/sim.hpp"
#include "truth/truth.hpp"

#include <chrono>
#include <cstdio>
#include <string>

using namespace carm::fit;

namespace {

struct Case {
  std::string name;
  bool flex_carm = true, lattice = true, two_sids = false;
  double heldout_sid = 1000;
};

void run(const Case& c) {
  const SimCarm carm = c.flex_carm ? default_flex_carm() : default_carm();
  SimOptions so;
  so.seed = 2026;
  so.noise_px = 0.1;
  if (c.two_sids) {
    so.sids = {1000, 1150};
    so.plate_series = true;
  }
  if (c.lattice) so.phantom = lattice_phantom(Vec3::Zero(), 7, 25.0);  // sees all 11 camera DOF
  SimTruth truth;
  const Dataset d = simulate(carm, so, &truth);
  std::vector<Ray> rays;
  for (const SimViewTruth& v : truth.views)
    if (v.setup == Setup::Motion) rays.push_back(central_ray(v.P));
  const std::vector<Vec3> lattice = lattice_around(rays_centre(rays), 100.0, 5);
  std::vector<ViewKey> at;
  for (const Orientation& o : paper_holdout_grid()) at.push_back({o.alpha_deg, o.beta_deg, c.heldout_sid});
  std::printf("\n%s (held out at SID %.0f mm)\n\n", c.name.c_str(), c.heldout_sid);
  std::printf("| model | kind written | fit rms px | held-out mean px | max px | s |\n");
  std::printf("| --- | --- | ---: | ---: | ---: | ---: |\n");
  double rigid = 0;
  for (int k = 0; k < 2; ++k) {
    FitOptions fo;
    fo.kind = k == 0 ? (c.two_sids ? ModelKind::M3 : ModelKind::M2) : ModelKind::Flex;
    fo.accept_poor_fit = true;  // the rigid models miss a bending gantry: judged, not gated
    const auto t0 = std::chrono::steady_clock::now();
    const FitResult r = calibrate(d, fo);
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const TruthSummary e = model_truth_error(
        r.model, at, [&](double a, double b, double sid) { return carm.P(a, b, sid); }, lattice);
    if (k == 0) rigid = e.mean_px;
    std::printf("| %s | %s | %.4f | %.4f | %.4f | %.1f |\n", model_kind_name(*fo.kind),
                model_kind_name(r.model.kind), r.rms_px, e.mean_px, e.max_px, s);
    if (k == 1) std::printf("\nflex / rigid held-out mean: %.3f\n", e.mean_px / rigid);
  }
}

}  // namespace

int main() {
  std::printf("carm-bench-flex-sim: the paper's 56-view grid, 0.1 px noise, seed 2026\n");
  run({"bending gantry, 3-D lattice phantom, SID 1000", true, true, false, 1000});
  run({"bending gantry, the paper's planar board, SID 1000", true, false, false, 1000});
  run({"bending gantry, 3-D lattice, SIDs 1000 + 1150 and the plate series", true, true, true, 1075});
  run({"rigid C-arm (the default), the paper's board, SID 1000", false, false, false, 1000});
  return 0;
}
