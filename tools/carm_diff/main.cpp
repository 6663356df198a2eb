// carm-diff A.carm B.carm: where and by how much two models disagree (docs/check.md).
#include "diff_report.hpp"
#include "model_diff.hpp"
#include "tool_main.hpp"

#include "cli_options/cli_options.hpp"
#include "util/output_set.hpp"

#include <iostream>
#include <sstream>
#include <string>
#include <vector>

namespace carm::fit {
namespace {

constexpr const char* kVersion = "carm-diff " CARM_FITTER_VERSION;
constexpr int kExitOk = 0;  // and tool_main.hpp's 1, 2, 3

constexpr const char* kUsage =
    "usage: carm-diff A.carm B.carm [options]\n"
    "  Where two models disagree: the pixel difference of their projections of a lattice\n"
    "  around A's isocentre (5x5x5 points, +-100 mm), over a grid of their common domain,\n"
    "  with B's world first aligned to A's by one rigid transform.\n"
    "  --report R.json   the report (default A.diff.json); the heat maps go to R.svg\n"
    "  --grid N          N x N read-outs over (alpha, beta) per SID (default 13)\n"
    "  --sid S1,S2,...   the SIDs of the maps (default: 3 over the common SID range)\n"
    "  --same-world      no alignment: the models share one world frame\n"
    "  --quiet           only the closing line\n"
    "exit status: 0 compared; 1 refused (different image sizes, no common domain) or\n"
    "failure; 2 usage error or refused output path; 3 a model cannot be loaded.\n"
    "Details: docs/check.md\n";

const cli::Program kCli{"carm-diff", kUsage};

struct Options {
  std::string a, b, report;
  DiffOptions diff;
  bool quiet = false;
};

Options parse(int argc, char** argv) {
  Options o;
  std::vector<std::string> positional;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "-h" || a == "--help") {
      std::cout << kUsage;
      std::exit(kExitOk);
    } else if (a == "--report") {
      o.report = kCli.value(argc, argv, &i);
    } else if (a == "--grid") {
      o.diff.n_alpha = o.diff.n_beta = static_cast<int>(kCli.integer(a, kCli.value(argc, argv, &i), 1, 181));
    } else if (a == "--sid") {
      std::stringstream list(kCli.value(argc, argv, &i));
      for (std::string item; std::getline(list, item, ',');) {
        const double s = kCli.number(a, item);
        if (s < 300 || s > 2000) kCli.usage_error("--sid: " + item + " mm is outside [300, 2000] mm");
        o.diff.sids.push_back(s);
      }
      if (o.diff.sids.empty()) kCli.usage_error("--sid needs at least one SID");
    } else if (a == "--same-world") {
      o.diff.align = false;
    } else if (a == "--quiet") {
      o.quiet = true;
    } else if (!a.empty() && a[0] == '-') {
      kCli.usage_error("unknown option " + a);
    } else {
      positional.push_back(a);
    }
  }
  if (positional.size() != 2)
    kCli.usage_error("expected A.carm and B.carm, got " + std::to_string(positional.size()) +
                     " argument(s)");
  o.a = positional[0];
  o.b = positional[1];
  if (o.report.empty()) o.report = path_stem(o.a, ".carm") + ".diff.json";
  return o;
}

int run(const Options& o, OutputSet& out) {
  const ModelFile a(o.a), b(o.b);  // ModelLoadError: exit 3
  out.input(o.a, "model A");
  out.input(o.b, "model B");
  const std::string svg = path_stem(o.report, ".json") + ".svg";
  out.output(o.report, "the diff report", "--report");
  out.output(svg, "the heat maps (named after --report)", "--report");
  out.lock();
  const ModelDiff d = diff_models(a, b, o.diff);
  out.write(o.report, diff_report_json(d, o.a, o.b, kVersion));
  out.write(svg, diff_report_svg(d, o.a, o.b));
  out.commit();
  if (!o.quiet) std::cout << diff_summary_text(d);
  std::cout << out.written_line() << "\n";
  return kExitOk;
}

}  // namespace
}  // namespace carm::fit

int main(int argc, char** argv) {
  using namespace carm::fit;
  const Options o = parse(argc, argv);
  OutputSet out("carm-diff");
  return run_tool("carm-diff", out, [&] { return run(o, out); }, [&](const std::exception& e) {
    if (dynamic_cast<const DiffRefusal*>(&e)) return "cannot compare: " + std::string(e.what());
    return "failed on " + o.a + " and " + o.b + ": " + e.what();
  });
}
