// carm-import-projtable: a real C-arm's calibrated geometry (CONRAD projTable) as a carm
// dataset plus its truth file (docs/realdata.md).
#include "import_projtable/projtable.hpp"

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <string>

using namespace carm::fit;

namespace {

const char* kUsage = R"(usage: carm-import-projtable PROJTABLE.txt --out DIR [options]

Projects a virtual phantom through each real 3x4 matrix of a CONRAD projTable and writes
DIR/dataset.json (every STRIDE-th view, at the console's primary/secondary angles) and
DIR/truth.json (the real matrices: "views" parallel to the dataset, "holdout" the others;
for carm-fit --truth). The matrices are mirrored; both files use the flipped image
u' = W - 1 - u.

options:
  --phantom lattice|board  3-D lattice around the isocentre (default) or the paper's board
  --lattice-n N            lattice points per axis (default 6)
  --lattice-pitch MM       lattice pitch (default 32)
  --stride S               every S-th view is calibrated (default 8)
  --offset O               the first calibrated view, 0..S-1 (default 0)
  --secondary constant|file  one secondary for the run, the table's mean rounded to
                           0.1 deg (default), or the file's per-view value
  --noise PX               Gaussian pixel noise sigma (default 0)
  --seed N                 noise seed (default 1)
  --sid MM                 console SID to write (default: median f * pixel spacing)
  --pixel-spacing MM       detector pitch (default 0.308)
  --width W --height H     image size (default 1240 x 960)
exit status: 0 ok, 1 bad input (the message names it), 2 bad usage
)";

}  // namespace

int main(int argc, char** argv) {
  ImportOptions opt;
  std::string in, out;
  try {
    for (int i = 1; i < argc; ++i) {
      const std::string a = argv[i];
      auto value = [&]() -> std::string {
        if (i + 1 >= argc) throw std::invalid_argument(a + " needs a value");
        return argv[++i];
      };
      if (a == "-h" || a == "--help") {
        std::cout << kUsage;
        return 0;
      } else if (a == "--out") out = value();
      else if (a == "--phantom") opt.phantom = value();
      else if (a == "--lattice-n") opt.lattice_n = std::stoi(value());
      else if (a == "--lattice-pitch") opt.lattice_pitch_mm = std::stod(value());
      else if (a == "--stride") opt.stride = std::stoi(value());
      else if (a == "--offset") opt.offset = std::stoi(value());
      else if (a == "--secondary") opt.secondary = value();
      else if (a == "--noise") opt.noise_px = std::stod(value());
      else if (a == "--seed") opt.seed = std::stoull(value());
      else if (a == "--sid") opt.sid_mm = std::stod(value());
      else if (a == "--pixel-spacing") opt.pixel_spacing_mm = std::stod(value());
      else if (a == "--width") opt.width = std::stoi(value());
      else if (a == "--height") opt.height = std::stoi(value());
      else if (!a.empty() && a[0] == '-') throw std::invalid_argument("unknown option " + a);
      else if (in.empty()) in = a;
      else throw std::invalid_argument("more than one input file: " + a);
    }
    if (in.empty() || out.empty()) throw std::invalid_argument("need PROJTABLE.txt and --out DIR");
    opt.validate();
  } catch (const std::exception& e) {
    std::cerr << "carm-import-projtable: " << e.what() << "\n" << kUsage;
    return 2;
  }
  try {
    const ProjTable table = read_projtable(in);
    const Imported imp = import_projtable(table, opt);
    std::filesystem::create_directories(out);
    write_dataset(imp.data, out + "/dataset.json");
    write_text_atomically(imported_truth_json(imp, table), out + "/truth.json");
    std::printf("%zu views read; %zu calibrated, %zu held out; SID from f * pitch %.1f..%.1f mm "
                "(median %.1f); isocentre (%.1f, %.1f, %.1f) mm; alpha %.2f..%.2f deg\n",
                table.views.size(), imp.calibrated.size(), imp.holdout.size(), imp.sid_min_mm,
                imp.sid_max_mm, imp.sid_median_mm, imp.isocentre.x(), imp.isocentre.y(),
                imp.isocentre.z(), imp.data.views.front().alpha_deg, imp.data.views.back().alpha_deg);
  } catch (const std::exception& e) {
    std::cerr << "carm-import-projtable: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
