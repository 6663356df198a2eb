// flex_phantom_sim OUTDIR: carm-sim --flex --holdout with a 3-D phantom instead of the planar
// board. carm-sim has no phantom option; a planar board leaves the flex terms poorly
// determined (docs/model.md, "Flex"), a lattice determines them. Writes OUTDIR/dataset.json,
// OUTDIR/truth.json (with the held-out views' truth) and OUTDIR/holdout.json, the files of
// carm-sim, for the end-to-end test cli_e2e.py flex_phantom.
#include "sim/sim.hpp"

#include <cstdio>
#include <fstream>
#include <string>

namespace {

bool write(const std::string& path, const std::string& text) {
  std::ofstream f(path, std::ios::binary | std::ios::trunc);
  f << text;
  f.close();
  if (!f) std::fprintf(stderr, "flex_phantom_sim: cannot write %s\n", path.c_str());
  return static_cast<bool>(f);
}

}  // namespace

int main(int argc, char** argv) {
  using namespace carm::fit;
  if (argc != 2) {
    std::fprintf(stderr, "usage: flex_phantom_sim OUTDIR (an existing folder)\n");
    return 2;
  }
  const std::string out = argv[1];
  // A 6 x 6 x 6 lattice at 32 mm pitch (+-80 mm), centred where the paper's board lies:
  // tools/import_projtable's default phantom, seen alike from every orientation.
  Vec3 centre = Vec3::Zero();
  const std::map<int, Vec3> board = paper_board();
  for (const auto& [id, X] : board) centre += X;
  centre /= static_cast<double>(board.size());
  SimOptions opt;
  opt.phantom = lattice_phantom(centre, 6, 32.0);
  opt.phantom_name = "lattice-6x6x6-32mm";
  const SimCarm carm = default_flex_carm(1.0);
  SimTruth truth, htruth;
  const Dataset d = simulate(carm, opt, &truth);
  SimOptions hopt = opt;
  hopt.seed = opt.seed ^ 0x9e3779b97f4a7c15ULL;  // its own noise stream, as carm-sim's
  hopt.orientations = paper_holdout_grid();
  const Dataset h = simulate(carm, hopt, &htruth);
  const bool ok = write(out + "/dataset.json", dataset_to_json(d, out + "/dataset.json")) &&
                  write(out + "/holdout.json", dataset_to_json(h, out + "/holdout.json")) &&
                  write(out + "/truth.json", truth_to_json(truth, &htruth));
  if (!ok) return 1;
  std::printf("flex_phantom_sim: %zu views, %zu held-out views, %zu phantom points\n",
              d.views.size(), h.views.size(), opt.phantom.size());
  return 0;
}
