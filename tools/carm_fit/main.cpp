// carm-fit: calibrates a C-arm from a dataset and writes MODEL.carm, MODEL.json and the
// report. Usage and exit codes: usage_text() in args.cpp, docs/usage.md.
#include "args.hpp"
#include "image_input.hpp"
#include "plot/fit_report_json.hpp"

#include "blob/blob.hpp"
#include "board/board.hpp"
#include "calib/calibrate.hpp"
#include "dataset/dataset.hpp"
#include "detect/detect.hpp"
#include "imageio/imageio.hpp"
#include "plot/fit_report_svg.hpp"
#include "truth/truth.hpp"
#include "truth/truth_match.hpp"
#include "util/hex.hpp"
#include "util/output_set.hpp"
#include "util/sha256.hpp"

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <iostream>
#include <utility>
#include <vector>

namespace carm::fit {
namespace {

constexpr const char* kFitterVersion = "carm-fit " CARM_FITTER_VERSION;

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// Progress on stderr. On a terminal one line per stage, redrawn with \r; otherwise (logs,
// CI) a line at the start of a stage and at each quarter, so logs stay short.
class Progress {
 public:
  Progress(bool enabled, std::string prefix)
      : enabled_(enabled), tty_(isatty(STDERR_FILENO) == 1), prefix_(std::move(prefix)) {}
  ~Progress() { end_line(); }

  void operator()(const std::string& stage, double fraction) {
    if (!enabled_) return;
    const int pct = static_cast<int>(std::lround(100.0 * std::clamp(fraction, 0.0, 1.0)));
    if (stage != stage_) {
      end_line();
      stage_ = stage;
      last_pct_ = -100;
    }
    if (tty_) {
      if (pct == last_pct_) return;
      std::fprintf(stderr, "\r%s%-24s %3d%%", prefix_.c_str(), stage.c_str(), pct);
      open_ = true;
    } else {
      if (pct / 25 == last_pct_ / 25 && pct != 100) return;
      if (pct == 100 && last_pct_ == 100) return;
      std::fprintf(stderr, "%s%-24s %3d%%\n", prefix_.c_str(), stage.c_str(), pct);
    }
    last_pct_ = pct;
    std::fflush(stderr);
  }

  void end_line() {
    if (open_) std::fputc('\n', stderr);
    open_ = false;
  }

 private:
  bool enabled_, tty_, open_ = false;
  std::string prefix_, stage_;
  int last_pct_ = -100;
};

// The report's entry of a baseline calibrate() fitted beside the model.
Baseline report_baseline(const BaselineFit& fit, const char* name, const Truth* truth) {
  Baseline b;
  b.name = name;
  b.ran = fit.ran;
  b.error = fit.error;
  if (!fit.ran) return b;
  const FitResult& r = fit.result;
  b.rms_px = r.rms_px;
  b.mean_px = r.mean_px;
  b.max_px = r.max_px;
  b.n_points = r.n_points;
  b.n_params = r.n_params;
  b.seconds = r.seconds;
  if (truth) b.truth = model_truth_error(r.model, *truth);
  return b;
}

// "R.json" -> "R.svg"; any other name gets ".svg" appended.
std::string svg_path_for(const std::string& report_path) {
  const std::string ext = ".json";
  if (report_path.size() > ext.size() &&
      report_path.compare(report_path.size() - ext.size(), ext.size(), ext) == 0)
    return report_path.substr(0, report_path.size() - ext.size()) + ".svg";
  return report_path + ".svg";
}

// The four outputs, named after -o and --report.
void declare_outputs(const CliOptions& cli, OutputSet* out) {
  out->output(cli.output, "the model", "-o");
  out->output(json_path_for(cli.output), "the model's JSON twin (named after -o)", "-o");
  out->output(cli.report, "the report", "--report");
  out->output(svg_path_for(cli.report), "the report's plots (named after --report)", "--report");
}

int run(const CliOptions& cli, OutputSet& out) {
  const auto t0 = std::chrono::steady_clock::now();
  // Every output path is checked, and locked, before any work.
  ImageInput images;
  DatasetInput file;  // a dataset file is read, hashed and parsed once
  bool from_images = find_image_folder(cli.dataset, &images);
  if (from_images)
    for (const std::string& f : images.files) out.input(f, "the image");
  else
    out.input(cli.dataset, "the dataset");
  out.input(cli.truth, "the truth file (--truth)");
  out.input(cli.phantom, "the board file (--phantom)");
  declare_outputs(cli, &out);
  out.lock();  // check() first: OutputPathError, exit 2
  if (!from_images) {
    file = read_dataset_input(cli.dataset);
    from_images = !file.image_views.empty();
    if (from_images) {
      images = image_input_from_views(file.image_views);
      for (const std::string& f : images.files) out.input(f, "the image");
      out.check();  // the images a dataset names are inputs too
    }
  }
  // DatasetError names file/view/field; detection names each image it could not use.
  Dataset data = from_images ? detect_image_input(images, cli.phantom, cli.detect, cli.quiet, "carm-fit")
                              : dataset_from_json(*file.json, cli.dataset);
  file.json.reset();  // the tree of a large dataset is not needed past this point
  if (from_images) {  // the file reader ran these already; detected points need them too
    if (data.path.empty()) data.path = cli.dataset;
    check_dataset_physics(data);
  }
  for (const std::string& w : data.warnings) std::cerr << "carm-fit: warning: " << w << "\n";
  if (!from_images && (!cli.phantom.empty() || cli.detect_options_given))
    throw UsageError("--phantom and the detection options (--wire-width, --wires-bright, "
                     "--wires-dark, --dewarp) apply to image input only; " + cli.dataset +
                     " already holds points");

  std::optional<Truth> truth;
  if (!cli.truth.empty()) truth = read_truth_json(cli.truth);
  if (truth) check_truth_matches(data, *truth, cli.truth);  // before the fit, not after

  const Sha256Digest digest = from_images ? images.digest : file.file_digest;

  FitOptions opt;
  opt.kind = cli.kind;
  opt.deg_u = cli.deg_u;
  opt.deg_v = cli.deg_v;
  opt.seed = cli.seed;
  opt.accept_poor_fit = cli.accept_poor_fit;
  opt.flex_auto = cli.flex_auto;
  opt.dataset_sha256 = digest;
  opt.flex_basis = cli.flex_basis;
  try {
    opt.validate();
  } catch (const std::invalid_argument& e) {
    throw UsageError(e.what());
  }
  Progress progress(!cli.quiet, "carm-fit: ");
  opt.progress = [&progress](const std::string& s, double f) { progress(s, f); };

  // The baselines start from the fit's initialisation and M1 stage (one calibrate() call);
  // with --jobs >= 2 the Dumay fit runs on a thread of its own.
  opt.jobs = resolve_jobs(cli.detect.jobs);
  std::vector<std::pair<ModelKind, const char*>> baseline_kinds;
  if (cli.baselines) {
    if (cli.kind != ModelKind::Dumay) baseline_kinds.emplace_back(ModelKind::Dumay, "dumay");
    if (cli.kind != ModelKind::PerView) baseline_kinds.emplace_back(ModelKind::PerView, "per_view");
  }
  std::vector<ModelKind> kinds;
  for (const auto& k : baseline_kinds) kinds.push_back(k.first);
  std::vector<BaselineFit> baselines;
  // The quality gate (fit_run.cpp) throws QualityGateError here, before any temp file
  // exists; main() maps it to exit 4.
  FitResult fit = calibrate(data, opt, kinds, &baselines);
  progress.end_line();
  if (!fit.gate_passed)
    std::cerr << "carm-fit: warning: " << fit.gate_reason
              << " (written because of --accept-poor-fit)\n";
  if (!cli.quiet) {
    if (!cli.kind)
      std::cout << "carm-fit: no --model given; fitted " << model_kind_name(fit.model.kind)
                << ", the most general model this dataset supports\n";
    for (const std::string& n : fit.notes) std::cout << "carm-fit: note: " << n << "\n";
    std::cout.flush();  // before the baselines' lines on stderr, which is not buffered
  }

  ReportContext ctx;
  ctx.dataset_path = cli.dataset;
  ctx.dataset_sha256_hex = to_hex(digest.data(), digest.size());
  ctx.dataset_warnings = data.warnings;
  ctx.seed = cli.seed;
  ctx.blob_path = cli.output;
  ctx.json_path = json_path_for(cli.output);
  ctx.fitter_version = kFitterVersion;
  if (truth) {
    ctx.truth_path = cli.truth;
    ctx.truth = model_truth_error(fit.model, *truth);
    ctx.truth_holdout = model_holdout_error(fit.model, *truth);
  }
  for (std::size_t k = 0; k < baselines.size(); ++k)
    ctx.baselines.push_back(
        report_baseline(baselines[k], baseline_kinds[k].second, truth ? &*truth : nullptr));

  // calibrate() wrote the flags and the provenance (FitOptions::dataset_sha256 included).
  const Model& m = fit.model;

  ctx.total_seconds = seconds_since(t0);
  const std::string report = report_json(fit, ctx);
  const std::vector<std::uint8_t> blob = encode_blob(m);
  const std::string twin = blob_to_json(m);
  const std::string svg = fit_report_svg(fit, "carm-fit " + cli.dataset);
  const std::string svg_path = svg_path_for(cli.report);
  // All four or none: temp files first, renamed together (util/output_set.hpp).
  out.write(cli.output, blob);
  out.write(ctx.json_path, twin);
  out.write(cli.report, report);
  out.write(svg_path, svg);
  out.commit();
  if (!cli.quiet)
    std::cout << summary_text(fit, ctx) << "plots      " << svg_path << "\n"
              << out.written_line() << "\n";
  return kExitOk;
}

}  // namespace
}  // namespace carm::fit

int main(int argc, char** argv) {
  using namespace carm::fit;
  CliOptions cli;
  try {
    cli = parse_args(std::vector<std::string>(argv + 1, argv + argc));
  } catch (const UsageError& e) {
    std::cerr << "carm-fit: " << e.what() << "\nTry 'carm-fit --help'. Nothing was written.\n";
    return kExitUsage;
  }
  if (cli.help) {
    std::cout << usage_text();
    return kExitOk;
  }
  // Every failure says what was and was not written (the set knows).
  OutputSet out("carm-fit");
  auto fail = [&](const std::string& message, const std::string& hint) {
    std::cerr << "carm-fit: " << message << "\n" << (hint.empty() ? "" : hint + " ")
              << out.written_line() << "\n";
  };
  try {
    return run(cli, out);
  } catch (const DatasetError& e) {
    fail("bad dataset: " + std::string(e.what()),
         "Fix the dataset (format: docs/dataset-format.md) and run again.");
  } catch (const TruthFileError& e) {
    fail("bad truth file: " + std::string(e.what()),
         "Pass the truth.json that carm-sim wrote with this dataset.");
  } catch (const QualityGateError& e) {
    fail(cli.dataset + ": " + e.what(),
         "Fix the input, or pass --accept-poor-fit to write this model anyway.");
    return kExitQualityGate;
  } catch (const FitError& e) {
    fail("cannot calibrate from " + cli.dataset + ": " + e.what(), "");
  } catch (const UsageError& e) {
    std::cerr << "carm-fit: " << e.what() << "\nTry 'carm-fit --help'. " << out.written_line()
              << "\n";
    return kExitUsage;
  } catch (const OutputPathError& e) {
    fail(e.what(), "");
    return kExitUsage;
  } catch (const ImageError& e) {
    fail("cannot read an image: " + std::string(e.what()), "");
  } catch (const BoardError& e) {
    fail("bad board file: " + std::string(e.what()), "Fix it (format: docs/board.md) and run again.");
  } catch (const OutputWriteError& e) {
    fail(e.what(), "");
  } catch (const std::exception& e) {
    fail("failed on " + cli.dataset + ": " + e.what(), "");
  }
  return kExitFailure;
}
