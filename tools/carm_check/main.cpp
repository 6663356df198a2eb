// carm-check MODEL.carm INPUT: verifies an installed calibration from a few new views of
// the board (docs/check.md). INPUT is read as carm-fit reads its dataset argument: a
// dataset with points, an image-only dataset, or a folder of images (DICOM, PNG, TIFF).
#include "check.hpp"
#include "check_report.hpp"
#include "model_file.hpp"
#include "tool_main.hpp"

#include "cli_options/cli_options.hpp"
#include "detect_options/detect_options.hpp"
#include "dataset_input.hpp"
#include "image_input.hpp"

#include "board/board.hpp"
#include "dataset/dataset_json.hpp"
#include "imageio/imageio.hpp"
#include "util/output_set.hpp"

#include <cmath>
#include <iostream>
#include <string>
#include <vector>

namespace carm::fit {
namespace {

constexpr const char* kVersion = "carm-check " CARM_FITTER_VERSION;
constexpr int kExitPass = 0, kExitWarn = 5, kExitFail = 6;  // and tool_main.hpp's 1, 2, 3

const std::string kUsage = std::string(
    "usage: carm-check MODEL.carm INPUT [options]\n"
    "  Checks an installed calibration: INPUT holds a few new views of the board (a dataset\n"
    "  with points, an image-only dataset, or a folder of DICOM/PNG/TIFF images), taken\n"
    "  with the board fixed. One board pose is fitted to all views; the rest is the\n"
    "  model's error, in px and in mm at the isocentre.\n"
    "  --report R.json    the report (default MODEL.check.json); its plots go to R.svg\n"
    "  --warn-px X        warn when the worst view's rms exceeds X px (default 1)\n"
    "  --fail-px X        fail when it exceeds X px (default 2)\n"
    "  --warn-mm X, --fail-mm X   the same on the rms in mm at the isocentre (off by default)\n"
    "  --phantom B.json   the board of image input (default: the default board)\n"
    "  --min-points N     views with fewer points are left out (default 6)\n"
    "  --quiet            no progress and no per-view lines\n"
    "detection options (image input; as carm-detect and carm-fit):\n") +
    detect_options_usage(21) + std::string(
    "exit status: 0 pass, 5 warn, 6 fail (the report is written in all three); 1 bad input\n"
    "or failure, 2 usage error or refused output path, 3 the model cannot be loaded.\n"
    "Details: docs/check.md\n");

const cli::Program kCli{"carm-check", kUsage.c_str()};

struct Options {
  std::string model, input, report, phantom;
  bool quiet = false, detect_given = false;
  DetectOptions detect;
  long long min_points = 6;
  CheckThresholds limits;
};

Options parse(int argc, char** argv) {
  Options o;
  std::vector<std::string> positional;
  const std::vector<std::string> args(argv, argv + argc);
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    std::size_t k = std::size_t(i);
    bool detect_option = false;
    try {
      detect_option = parse_detect_option(args, &k, &o.detect);
    } catch (const DetectOptionError& e) {
      kCli.usage_error(e.what());
    }
    if (detect_option) {
      i = int(k);
      o.detect_given = true;
    } else if (a == "-h" || a == "--help") {
      std::cout << kUsage;
      std::exit(kExitPass);
    } else if (a == "--report") {
      o.report = kCli.value(argc, argv, &i);
    } else if (a == "--warn-px") {
      o.limits.warn_px = kCli.number(a, kCli.value(argc, argv, &i));
    } else if (a == "--fail-px") {
      o.limits.fail_px = kCli.number(a, kCli.value(argc, argv, &i));
    } else if (a == "--warn-mm") {
      o.limits.warn_mm = kCli.number(a, kCli.value(argc, argv, &i));
    } else if (a == "--fail-mm") {
      o.limits.fail_mm = kCli.number(a, kCli.value(argc, argv, &i));
    } else if (a == "--phantom") {
      o.phantom = kCli.value(argc, argv, &i);
    } else if (a == "--min-points") {
      o.min_points = kCli.integer(a, kCli.value(argc, argv, &i), 4, 100000);
    } else if (a == "--quiet") {
      o.quiet = true;
    } else if (!a.empty() && a[0] == '-') {
      kCli.usage_error("unknown option " + a);
    } else {
      positional.push_back(a);
    }
  }
  if (positional.size() != 2)
    kCli.usage_error("expected MODEL.carm and INPUT, got " + std::to_string(positional.size()) +
                     " argument(s)");
  o.model = positional[0];
  o.input = positional[1];
  if (o.report.empty()) o.report = path_stem(o.model, ".carm") + ".check.json";
  try {
    o.limits.validate();
  } catch (const std::invalid_argument& e) {
    kCli.usage_error(e.what());
  }
  return o;
}

// INPUT as carm-fit reads it (tools/carm_fit/dataset_input.hpp, image_input.hpp): images
// (a folder, or a dataset that only names them) or a dataset with points.
struct Input {
  bool from_images = false;
  ImageInput images;
  DatasetInput file;
};

// Which kind INPUT is; before the lock, so that a usage error leaves no lock file behind.
Input classify_input(const Options& o) {
  Input in;
  in.from_images = find_image_folder(o.input, &in.images);
  if (!in.from_images) {
    in.file = read_dataset_input(o.input);
    in.from_images = !in.file.image_views.empty();
    if (in.from_images) in.images = image_input_from_views(in.file.image_views);
  }
  if (!in.from_images && (!o.phantom.empty() || o.detect_given))
    kCli.usage_error("--phantom and the detection options apply to image input only; " + o.input +
                     " already holds points");
  return in;
}

Dataset read_input(const Options& o, const Input& in, OutputSet& out) {
  if (!in.from_images) return dataset_from_json(*in.file.json, o.input);
  for (const std::string& f : in.images.files) out.input(f, "the image");
  out.check();
  Dataset d = detect_image_input(in.images, o.phantom, o.detect, o.quiet, "carm-check");
  if (d.path.empty()) d.path = o.input;
  check_dataset_physics(d);
  return d;
}

int run(const Options& o, OutputSet& out) {
  const ModelFile model(o.model);  // ModelLoadError: exit 3, before anything else
  out.input(o.model, "the model");
  out.input(o.input, "the input");
  out.input(o.phantom, "the board file (--phantom)");
  const std::string svg = path_stem(o.report, ".json") + ".svg";
  out.output(o.report, "the check report", "--report");
  out.output(svg, "the check report's plots (named after --report)", "--report");
  const Input input = classify_input(o);
  out.lock();
  const Dataset data = read_input(o, input, out);
  for (const std::string& w : data.warnings) std::cerr << "carm-check: warning: " << w << "\n";
  const CheckResult r = run_check(model, data, o.limits, static_cast<std::size_t>(o.min_points));
  CheckContext ctx;
  ctx.model_path = o.model;
  ctx.model_kind = model.kind_name();
  ctx.input_path = o.input;
  ctx.tool_version = kVersion;
  ctx.limits = o.limits;
  ctx.pixel_pitch_mm = model.info().pixel_pitch_mm;
  out.write(o.report, check_report_json(r, ctx));
  out.write(svg, check_report_svg(r, ctx));
  out.commit();
  for (const std::string& n : r.notes) std::cerr << "carm-check: note: " << n << "\n";
  if (!o.quiet) std::cout << check_summary_text(r);
  else std::cout << "verdict   " << verdict_name(r.verdict) << ": " << r.verdict_reason << "\n";
  std::cout << out.written_line() << "\n";
  return r.verdict == Verdict::Pass ? kExitPass : r.verdict == Verdict::Warn ? kExitWarn : kExitFail;
}

}  // namespace
}  // namespace carm::fit

int main(int argc, char** argv) {
  using namespace carm::fit;
  const Options o = parse(argc, argv);
  OutputSet out("carm-check");
  return run_tool("carm-check", out, [&] { return run(o, out); }, [&](const std::exception& e) {
    if (dynamic_cast<const DatasetError*>(&e))
      return "bad input: " + std::string(e.what()) + " (format: docs/dataset-format.md)";
    if (dynamic_cast<const CheckInputError*>(&e)) return "cannot check: " + std::string(e.what());
    if (dynamic_cast<const ImageError*>(&e)) return "cannot read an image: " + std::string(e.what());
    if (dynamic_cast<const BoardError*>(&e))
      return "bad board file: " + std::string(e.what()) + " (format: docs/board.md)";
    return "failed on " + o.input + ": " + e.what();
  });
}
