// carm-sim: writes a simulated calibration dataset and its truth (tools/sim/sim.hpp).
#include <sys/stat.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "cli_options/cli_options.hpp"
#include "dataset/physical_ranges.hpp"
#include "sim/sim.hpp"
#include "util/option_range.hpp"
#include "util/output_set.hpp"

namespace {

using namespace carm::fit;

const char* kUsage =
    "usage: carm-sim -o OUTDIR [options]\n"
    "Writes OUTDIR/dataset.json (docs/dataset-format.md) and OUTDIR/truth.json, together\n"
    "or not at all (docs/usage.md, Outputs).\n"
    "  -o, --out DIR        output folder (created if absent)\n"
    "  --seed N             seed of the noise stream, and of the C-arm with --random (default 1)\n"
    "  --random             draw a random non-ideal C-arm from the seed (default: the fixed one)\n"
    "  --noise PX           Gaussian pixel noise sigma (default 0.1)\n"
    "  --drop F             fraction of points dropped at random (default 0)\n"
    "  --outliers F         fraction of points displaced by 5-20 px (default 0)\n"
    "  --sid S1,S2,...      SIDs in mm, one full orientation grid each (default 1000)\n"
    "  --roll90             detector mounted with a 90 degree roll\n"
    "  --flip-alpha         alpha axis along -y of the reference frame\n"
    "  --flex               the gantry bends under gravity (docs/simulator.md): source and\n"
    "                       detector move by mm and tilt by tenths of a degree, the SID by\n"
    "                       up to ~35 mm over a wide sweep; truth.json carries the bent P\n"
    "  --flex-scale S       multiply every deflection by S in [0, 5] (default 1; needs --flex)\n"
    "  --plate-series       append the plate-on-detector series (SID 900..1200, 6 values)\n"
    "  --holdout            also write OUTDIR/holdout.json: the paper's held-out orientations\n"
    "                       (alpha {-25,-15,0,15,25} x beta {-25,-15,15,25}) at each SID\n"
    "  --holdout-sid S,...  SIDs of the held-out views (default: those of --sid)\n"
    "  -h, --help           this text\n"
    "Exit status: 0 written, 1 a failed write, 2 usage or a refused output path.\n";

const carm::cli::Program kCli{"carm-sim", kUsage};

std::vector<double> parse_list(const std::string& opt, const char* s) {
  std::vector<double> out;
  std::string item;
  for (const char* c = s;; ++c) {
    if (*c == ',' || *c == '\0') {
      if (item.empty()) kCli.usage_error(opt + ": empty item in \"" + s + "\"");
      out.push_back(kCli.number(opt, item.c_str()));
      item.clear();
      if (*c == '\0') break;
    } else {
      item += *c;
    }
  }
  return out;
}

std::size_t count_points(const Dataset& d) {
  std::size_t n = 0;
  for (const DatasetView& v : d.views) n += v.points.size();
  return n;
}

std::size_t count_outliers(const SimTruth& t) {
  std::size_t n = 0;
  for (const SimViewTruth& v : t.views) n += v.outlier_ids.size();
  return n;
}

// The bent gantry's spread over the written views: what the rigid chain cannot follow.
void print_flex_range(const SimCarm& carm, const SimTruth& t) {
  double lo = 1e300, hi = -1e300, tilt = 0;
  for (const SimViewTruth& v : t.views) {
    const double change = v.f * carm.pixel_pitch_mm - (v.sid_mm + carm.delta_mm);
    lo = std::min(lo, change);
    hi = std::max(hi, change);
    tilt = std::max(tilt, v.deflection.detector.tilt_rad.norm() / kDegToRad);
  }
  if (!t.views.empty())
    std::printf("flex: detector distance change %.2f..%.2f mm, detector tilt up to %.3f deg\n", lo,
                hi, tilt);
}

}  // namespace

int main(int argc, char** argv) {
  std::string out;
  std::uint64_t seed = 1;
  bool random = false, holdout = false, holdout_sid_given = false;
  bool flex = false, flex_scale_given = false;
  double flex_scale = 1.0;
  RandomCarmOptions ropt;
  SimOptions opt;
  std::vector<double> holdout_sids;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&]() -> const char* { return kCli.value(argc, argv, &i); };
    if (a == "-h" || a == "--help") {
      std::fputs(kUsage, stdout);
      return 0;
    } else if (a == "-o" || a == "--out") {
      out = value();
    } else if (a == "--seed") {
      const char* s = value();
      char* end = nullptr;
      errno = 0;
      const unsigned long long v = std::strtoull(s, &end, 10);
      if (end == s || *end != '\0' || errno != 0 || s[0] == '-')
        kCli.usage_error("--seed: expected a non-negative integer, got \"" + std::string(s) + "\"");
      seed = v;
    } else if (a == "--random") {
      random = true;
    } else if (a == "--noise") {
      opt.noise_px = kCli.number(a, value());
    } else if (a == "--drop") {
      opt.drop_fraction = kCli.number(a, value());
    } else if (a == "--outliers") {
      opt.outlier_fraction = kCli.number(a, value());
    } else if (a == "--sid") {
      opt.sids = parse_list(a, value());
    } else if (a == "--roll90") {
      ropt.roll90 = true;
    } else if (a == "--flip-alpha") {
      ropt.flip_alpha_sense = true;
    } else if (a == "--flex") {
      flex = true;
    } else if (a == "--flex-scale") {
      flex_scale = kCli.number(a, value());
      flex_scale_given = true;
    } else if (a == "--plate-series") {
      opt.plate_series = true;
    } else if (a == "--holdout") {
      holdout = true;
    } else if (a == "--holdout-sid") {
      holdout_sids = parse_list(a, value());
      holdout_sid_given = true;
    } else {
      kCli.usage_error("unknown option \"" + a + "\"");
    }
  }
  if (out.empty()) kCli.usage_error("-o OUTDIR is required");
  if (holdout_sid_given && !holdout) kCli.usage_error("--holdout-sid needs --holdout");
  if (flex_scale_given && !flex) kCli.usage_error("--flex-scale needs --flex");
  // Each option by name, in the units its help gives (SIDs: the C-arm's physical range).
  std::vector<std::string> bad = {range_error("--noise", opt.noise_px, 0, 1e3, "px"),
                                  range_error("--drop", opt.drop_fraction, 0, 0.99),
                                  range_error("--outliers", opt.outlier_fraction, 0, 1),
                                  range_error("--flex-scale", flex_scale, 0, 5)};
  for (double s : opt.sids) bad.push_back(range_error("--sid", s, kSidMinMm, kSidMaxMm, "mm"));
  for (double s : holdout_sids)
    bad.push_back(range_error("--holdout-sid", s, kSidMinMm, kSidMaxMm, "mm"));
  for (const std::string& b : bad)
    if (!b.empty()) kCli.usage_error(b);

  SimCarm carm = random ? random_carm(seed, ropt) : default_carm(ropt.roll90);
  if (!random && ropt.flip_alpha_sense) carm.kin.a = -carm.kin.a;
  if (flex) carm.flex = default_gravity_flex(flex_scale);
  opt.seed = seed;
  try {
    opt.validate();
  } catch (const std::exception& e) {
    kCli.usage_error(e.what());
  }

  OutputSet output("carm-sim");
  const std::string ds_path = out + "/dataset.json", truth_path = out + "/truth.json",
                    holdout_path = out + "/holdout.json";
  try {
    output.folder(out);
    output.output(ds_path, "the dataset", "-o");
    output.output(truth_path, "the truth file", "-o");
    if (holdout)
      output.output(holdout_path, "the held-out dataset", "-o");
    else  // an older run's held-out views would not match the new truth
      output.retire(holdout_path, "the held-out dataset");
    output.lock();
    SimTruth truth;
    const Dataset d = simulate(carm, opt, &truth);
    SimTruth htruth;
    if (holdout) {
      SimOptions hopt = opt;
      hopt.seed = seed ^ 0x9e3779b97f4a7c15ULL;  // its own noise stream
      hopt.orientations = paper_holdout_grid();
      hopt.sids = holdout_sid_given ? holdout_sids : opt.sids;
      hopt.plate_series = false;
      const Dataset h = simulate(carm, hopt, &htruth);
      output.write(holdout_path, dataset_to_json(h, holdout_path));
      std::printf("holdout.json: %zu views, %zu points\n", h.views.size(), count_points(h));
    }
    output.write(ds_path, dataset_to_json(d, ds_path));
    output.write(truth_path, truth_to_json(truth, holdout ? &htruth : nullptr));
    output.commit();  // the dataset and its truth appear together
    char flex_text[64] = "";
    if (flex) std::snprintf(flex_text, sizeof flex_text, ", bending under gravity x%g", flex_scale);
    std::printf("carm-sim: %s C-arm%s%s, seed %llu\n", carm.name.c_str(),
                carm.roll90 ? " (detector rolled 90 deg)" : "", flex_text,
                static_cast<unsigned long long>(seed));
    std::printf("dataset.json: %zu views, %zu points, %zu outliers, noise %.3g px\n",
                d.views.size(), count_points(d), count_outliers(truth), opt.noise_px);
    std::printf("truth: r %.3f mm, k %.6g px/mm, delta %.3f mm, plate eps %.3f mm\n", carm.kin.r,
                carm.k_px_per_mm(), carm.delta_mm, carm.plate_eps_mm());
    if (flex) print_flex_range(carm, truth);
    for (const std::string& w : d.warnings) std::printf("warning: %s\n", w.c_str());
    std::printf("%s\n", output.written_line().c_str());
  } catch (const OutputPathError& e) {
    std::fprintf(stderr, "carm-sim: %s\n%s\n", e.what(), output.written_line().c_str());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "carm-sim: %s\n%s\n", e.what(), output.written_line().c_str());
    return 1;
  }
  return 0;
}
