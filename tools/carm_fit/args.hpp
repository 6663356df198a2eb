// Command line of carm-fit (see usage_text() and docs/usage.md).
#pragma once

#include "detect/detect.hpp"
#include "model/model.hpp"

#include <cstdint>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

namespace carm::fit {

struct CliOptions {
  std::string dataset;                // DATASET.json
  std::string output;                 // MODEL.carm
  std::string report;                 // R.json; default: MODEL.report.json beside the blob
  std::string truth;                  // TRUTH.json of carm-sim; empty: none
  std::string phantom;                // BOARD.json for image input; empty: the default board
  DetectOptions detect;               // image input: detection options (detect_options.hpp)
  bool detect_options_given = false;  // any of them on the command line
  std::optional<ModelKind> kind;      // empty: the most general model the data supports
  int deg_u = -1, deg_v = -1;         // -1: chosen by cross-validation
  std::uint32_t seed = 1;
  bool quiet = false;
  bool baselines = true;              // also fit Dumay and per-view for comparison
  bool flex_auto = true;              // with no --model, try flex over M2 / M3
  std::optional<FlexBasisKind> flex_basis;  // --flex-basis; empty: both bases
  bool accept_poor_fit = false;       // write a fit the quality gate refuses (FitOptions)
  bool help = false;
};

// A usage error: exit code 2, message printed with a pointer to --help.
struct UsageError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// Parses argv (argv[0] is skipped). Throws UsageError naming the bad argument.
CliOptions parse_args(const std::vector<std::string>& args);

// "m1" ... "per-view" -> kind; throws UsageError listing the accepted names.
ModelKind parse_model_kind(const std::string& name);

// "X.carm" -> "X.json" and "X.report.json" (the suffix .carm is replaced; a name
// without it gets the suffixes appended).
std::string json_path_for(const std::string& blob_path);
std::string report_path_for(const std::string& blob_path);

std::string usage_text();

// Exit codes, documented in --help.
enum ExitCode { kExitOk = 0, kExitFailure = 1, kExitUsage = 2, kExitQualityGate = 4 };

}  // namespace carm::fit
