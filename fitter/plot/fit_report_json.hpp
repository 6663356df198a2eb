// The fit report (MODEL.report.json): every figure of a FitResult, the baselines fitted
// beside it and, with a truth file, the error against truth. Format: docs/usage.md. Its SVG
// twin, MODEL.report.svg, is fit_report_svg.hpp.
#pragma once

#include "calib/calibrate.hpp"
#include "truth/truth.hpp"

#include <optional>
#include <string>
#include <vector>

namespace carm::fit {

// A comparison fit on the same data (Dumay, per-view).
struct Baseline {
  std::string name;                 // "dumay", "per_view"
  bool ran = false;                 // false: skipped or failed (see error)
  std::string error;                // why it did not run
  double rms_px = 0, mean_px = 0, max_px = 0;
  int n_points = 0, n_params = 0;
  double seconds = 0;
  std::optional<TruthSummary> truth;
};

struct ReportContext {
  std::string dataset_path, dataset_sha256_hex;
  std::vector<std::string> dataset_warnings;
  std::uint32_t seed = 0;
  std::string truth_path;
  std::optional<TruthSummary> truth;          // of the chosen model, calibrated views
  std::optional<TruthSummary> truth_holdout;  // at the truth file's held-out views
  std::vector<Baseline> baselines;
  std::string blob_path, json_path;
  std::string fitter_version;
  double total_seconds = 0;            // the whole run, baselines included
};

// The report as JSON text (pretty-printed, numbers round-trippable).
std::string report_json(const FitResult& fit, const ReportContext& ctx);

// The short human summary carm-fit prints on stdout.
std::string summary_text(const FitResult& fit, const ReportContext& ctx);

}  // namespace carm::fit
