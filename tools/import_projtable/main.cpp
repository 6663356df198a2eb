// carm-import-projtable: a real C-arm's calibrated geometry (CONRAD projTable) as a carm
// dataset plus its truth file (docs/realdata.md).
#include "import_projtable/projtable.hpp"
#include "dataset/physical_ranges.hpp"
#include "util/option_range.hpp"
#include "util/output_set.hpp"

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <string>

using namespace carm::fit;

namespace {

const char* kUsage = R"(usage: carm-import-projtable PROJTABLE.txt --out DIR [options]

Projects a virtual phantom through each real 3x4 matrix of a CONRAD projTable and writes
DIR/dataset.json (every STRIDE-th view, at the console's primary/secondary angles) and
DIR/truth.json (the real matrices: "views" parallel to the dataset, "holdout" the others;
for carm-fit --truth), together or not at all (docs/usage.md, Outputs). The matrices are mirrored; both files use the flipped image
u' = W - 1 - u.

options:
  --phantom lattice|board  3-D lattice around the isocentre (default) or the paper's board
                           (then the board's frame is the world of both files)
  --board-facing DEG       the board faces the view at this written primary (default: the
                           middle of the range)
  --lattice-n N            lattice points per axis (default 6)
  --lattice-pitch MM       lattice pitch (default 32)
  --primary-range LO HI    only the views whose written primary (unwrapped, centred on
                           0: -98.6 .. 98.6 deg for CONRAD's run) is in [LO, HI] deg
                           (default: the whole run)
  --stride S               every S-th view (of the range) is calibrated (default 8)
  --offset O               the first calibrated view of the range, 0..S-1 (default 0)
  --secondary constant|file|round  one secondary for the run, the table's mean rounded
                           to 0.1 deg (default), the file's per-view value, or the file's
                           value rounded to 0.1 deg per view
  --noise PX               Gaussian pixel noise sigma (default 0)
  --seed N                 noise seed (default 1)
  --sid MM                 console SID to write (default: median f * pixel spacing)
  --pixel-spacing MM       detector pitch (default 0.308)
  --width W --height H     image size (default 1240 x 960)
exit status: 0 ok, 1 bad input (the message names it) or a failed write, 2 bad usage or a
refused output path
)";

// `v`, or std::invalid_argument naming `option` when it is outside [lo, hi].
double range_checked(const std::string& option, double v, double lo, double hi,
                     const std::string& unit = "") {
  const std::string e = range_error(option, v, lo, hi, unit);
  if (!e.empty()) throw std::invalid_argument(e);
  return v;
}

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
      // A whole finite number, else an error naming the option.
      auto number = [&]() -> double {
        const std::string v = value();
        char* end = nullptr;
        const double x = std::strtod(v.c_str(), &end);
        if (v.empty() || *end != '\0' || !std::isfinite(x))
          throw std::invalid_argument(a + ": expected a number, got \"" + v + "\"");
        return x;
      };
      auto integer = [&]() -> int {
        const double x = number();
        if (x != std::floor(x) || std::fabs(x) > 1e9)
          throw std::invalid_argument(a + ": expected an integer, got " + argv[i]);
        return static_cast<int>(x);
      };
      if (a == "-h" || a == "--help") {
        std::cout << kUsage;
        return 0;
      } else if (a == "--out") out = value();
      else if (a == "--phantom") opt.phantom = value();
      else if (a == "--board-facing") opt.board_facing_deg = number();
      else if (a == "--lattice-n") opt.lattice_n = integer();
      else if (a == "--lattice-pitch") opt.lattice_pitch_mm = number();
      else if (a == "--primary-range") {
        opt.primary_lo_deg = number();
        opt.primary_hi_deg = number();
      } else if (a == "--stride") opt.stride = integer();
      else if (a == "--offset") opt.offset = integer();
      else if (a == "--secondary") opt.secondary = value();
      else if (a == "--noise") opt.noise_px = number();
      else if (a == "--seed") opt.seed = static_cast<std::uint64_t>(range_checked(a, integer(), 0, 1e9));
      else if (a == "--sid") opt.sid_mm = range_checked(a, number(), kSidMinMm, kSidMaxMm, "mm");
      else if (a == "--pixel-spacing") opt.pixel_spacing_mm = range_checked(a, number(), kPixelPitchMinMm, kPixelPitchMaxMm, "mm");
      else if (a == "--width") opt.width = static_cast<int>(range_checked(a, integer(), 1, 16384, "px"));
      else if (a == "--height") opt.height = static_cast<int>(range_checked(a, integer(), 1, 16384, "px"));
      else if (!a.empty() && a[0] == '-') throw std::invalid_argument("unknown option " + a);
      else if (in.empty()) in = a;
      else throw std::invalid_argument("more than one input file: " + a);
    }
    if (in.empty() || out.empty()) throw std::invalid_argument("need PROJTABLE.txt and --out DIR");
    opt.validate();
  } catch (const std::exception& e) {
    std::cerr << "carm-import-projtable: " << e.what() << "\nNothing was written.\n" << kUsage;
    return 2;
  }
  OutputSet output("carm-import-projtable");
  const std::string ds_path = out + "/dataset.json", truth_path = out + "/truth.json";
  try {
    output.input(in, "the projTable");
    output.folder(out);
    output.output(ds_path, "the dataset", "--out");
    output.output(truth_path, "the truth file", "--out");
    output.lock();
    const ProjTable table = read_projtable(in);
    const Imported imp = import_projtable(table, opt);
    output.write(ds_path, dataset_to_json(imp.data, ds_path));
    output.write(truth_path, imported_truth_json(imp, table));
    output.commit();
    std::printf("%zu views read; %zu calibrated, %zu held out; SID from f * pitch %.1f..%.1f mm "
                "(median %.1f); isocentre (%.1f, %.1f, %.1f) mm; alpha %.2f..%.2f deg\n",
                table.views.size(), imp.calibrated.size(), imp.holdout.size(), imp.sid_min_mm,
                imp.sid_max_mm, imp.sid_median_mm, imp.isocentre.x(), imp.isocentre.y(),
                imp.isocentre.z(), imp.data.views.front().alpha_deg, imp.data.views.back().alpha_deg);
    std::printf("%s\n", output.written_line().c_str());
  } catch (const OutputPathError& e) {
    std::cerr << "carm-import-projtable: " << e.what() << "\n" << output.written_line() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "carm-import-projtable: " << e.what() << "\n" << output.written_line() << "\n";
    return 1;
  }
  return 0;
}
