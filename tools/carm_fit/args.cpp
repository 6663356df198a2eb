#include "args.hpp"

#include "detect_options/detect_options.hpp"

#include <cerrno>
#include <cstdlib>
#include <limits>

namespace carm::fit {

namespace {

long parse_int(const std::string& opt, const std::string& text, long lo, long hi) {
  errno = 0;
  char* end = nullptr;
  const long v = std::strtol(text.c_str(), &end, 10);
  if (text.empty() || *end != '\0' || errno != 0 || v < lo || v > hi)
    throw UsageError(opt + " expects an integer in [" + std::to_string(lo) + ", " +
                     std::to_string(hi) + "], got \"" + text + "\"");
  return v;
}

bool ends_with(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() && s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

std::string stem(const std::string& blob_path) {
  return ends_with(blob_path, ".carm") ? blob_path.substr(0, blob_path.size() - 5) : blob_path;
}

}  // namespace

ModelKind parse_model_kind(const std::string& name) {
  if (name == "m1") return ModelKind::M1;
  if (name == "m2") return ModelKind::M2;
  if (name == "m3") return ModelKind::M3;
  if (name == "dumay") return ModelKind::Dumay;
  if (name == "per-view") return ModelKind::PerView;
  if (name == "flex") return ModelKind::Flex;
  throw UsageError("--model expects one of m1, m2, m3, flex, dumay, per-view; got \"" + name + "\"");
}

std::string json_path_for(const std::string& blob_path) { return stem(blob_path) + ".json"; }
std::string report_path_for(const std::string& blob_path) {
  return stem(blob_path) + ".report.json";
}

CliOptions parse_args(const std::vector<std::string>& args) {
  CliOptions o;
  std::vector<std::string> positional;
  for (std::size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    auto value = [&](const std::string& opt) -> std::string {
      if (i + 1 >= args.size()) throw UsageError(opt + " needs a value");
      return args[++i];
    };
    bool detect_option = false;
    try {
      detect_option = parse_detect_option(args, &i, &o.detect);
    } catch (const DetectOptionError& e) {
      throw UsageError(e.what());
    }
    if (detect_option) {
      // --jobs also runs the baselines in parallel: it applies to a dataset file too.
      if (a != "--jobs") o.detect_options_given = true;
    } else if (a == "-h" || a == "--help") {
      o.help = true;
    } else if (a == "-o" || a == "--output") {
      o.output = value(a);
    } else if (a == "--model") {
      o.kind = parse_model_kind(value(a));
    } else if (a == "--report") {
      o.report = value(a);
    } else if (a == "--truth") {
      o.truth = value(a);
    } else if (a == "--phantom") {
      o.phantom = value(a);
    } else if (a == "--deg") {
      const std::string v = value(a);
      const std::size_t comma = v.find(',');
      if (comma == std::string::npos)
        throw UsageError("--deg expects two degrees U,V (e.g. --deg 2,3), got \"" + v + "\"");
      o.deg_u = static_cast<int>(parse_int("--deg", v.substr(0, comma), 0, 6));
      o.deg_v = static_cast<int>(parse_int("--deg", v.substr(comma + 1), 0, 6));
    } else if (a == "--seed") {
      o.seed = static_cast<std::uint32_t>(
          parse_int("--seed", value(a), 0, std::numeric_limits<std::uint32_t>::max()));
    } else if (a == "--quiet" || a == "-q") {
      o.quiet = true;
    } else if (a == "--no-baselines") {
      o.baselines = false;
    } else if (a == "--no-flex") {
      o.flex_auto = false;
    } else if (a == "--flex-basis") {
      const std::string v = value(a);
      o.flex_basis.reset();
      for (const FlexBasisKind k : {FlexBasisKind::Gravity, FlexBasisKind::Poly})
        if (v == flex_basis_name(k)) o.flex_basis = k;
      if (!o.flex_basis) throw UsageError("--flex-basis expects gravity or poly; got \"" + v + "\"");
    } else if (a == "--accept-poor-fit") {
      o.accept_poor_fit = true;
    } else if (a.size() > 1 && a[0] == '-') {
      throw UsageError("unknown option \"" + a + "\"");
    } else {
      positional.push_back(a);
    }
  }
  if (o.help) return o;
  if (positional.empty()) throw UsageError("missing DATASET.json");
  if (positional.size() > 1) throw UsageError("one dataset only; extra argument \"" + positional[1] + "\"");
  o.dataset = positional[0];
  if (o.output.empty()) throw UsageError("missing -o MODEL.carm");
  if (!ends_with(o.output, ".carm"))
    throw UsageError("the output must end in .carm (got \"" + o.output + "\"); the JSON twin and "
                     "the report are named after it");
  if (o.report.empty()) o.report = report_path_for(o.output);
  if (o.report == o.output || o.report == json_path_for(o.output))
    throw UsageError("--report \"" + o.report + "\" would overwrite the model files");
  if ((o.deg_u >= 0) && o.kind && (*o.kind == ModelKind::M1 || *o.kind == ModelKind::Dumay ||
                                   *o.kind == ModelKind::PerView))
    throw UsageError("--deg applies to --model m2 and m3 only");
  const bool flex_tried = o.kind ? *o.kind == ModelKind::Flex : o.flex_auto;
  if (!o.flex_auto && o.kind == ModelKind::Flex)
    throw UsageError("--no-flex contradicts --model flex");
  if (o.flex_basis && !flex_tried)
    throw UsageError("--flex-basis applies when flex is tried: with --model flex, or with no "
                     "--model and without --no-flex");
  return o;
}

std::string usage_text() {
  return R"(Usage: carm-fit DATASET.json -o MODEL.carm [options]
       carm-fit IMAGE_FOLDER -o MODEL.carm [--phantom BOARD.json] [options]

Calibrates a C-arm from a dataset (docs/dataset-format.md) and writes the model as
MODEL.carm (docs/blob-format.md), its readable twin MODEL.json, a report MODEL.report.json
and its plots MODEL.report.svg. Given a folder of images (DICOM, PNG, TIFF), or a dataset
whose views name an image and carry no points, it first detects the board's control points
in every image (docs/detection.md); DICOM files give their own angles and SID.

Options:
  -o, --output MODEL.carm  the model blob to write (required; must end in .carm)
  --model KIND             m1 | m2 | m3 | flex | dumay | per-view; default: the most
                           general model the data supports (M3 with a plate series or
                           >= 2 SIDs, else M2, else M1), then flex over M2 / M3 when
                           cross-validation says it predicts held-out orientations
                           better, and carm-fit says why. flex: M3 (M2 at one SID) with
                           the gantry's bending (docs/model.md), or that rigid model when
                           flex does not beat it at held-out orientations
  --no-flex                with no --model: do not try flex
  --flex-basis B           gravity | poly: the flex cross-validation tries only this
                           basis (default: both compete)
  --report R.json          the fit report (default: MODEL.report.json beside the blob)
  --deg U,V                degrees 0..6 of the u0, v0 polynomials (M2, M3; 6 is the
                           blob's limit); default: chosen by cross-validation over whole
                           orientations
  --seed N                 seed of the cross-validation folds, recorded in the outputs
                           (default 1)
  --truth TRUTH.json       carm-sim's truth file: also report the error against truth
                           (mean px over a 200 mm lattice around the isocentre) at every
                           calibrated view
  --no-baselines           skip the Dumay and per-view comparison fits
  --accept-poor-fit        write the model even when the quality gate refuses it
                           (residuals far above the per-view baseline or the noise,
                           docs/model.md) or the input checks find the angles, SIDs or
                           phantom implausible; the findings go into the report's notes
  --phantom BOARD.json     image input: the board or a bead plate (default: the paper's board, docs/board.md)
  -q, --quiet              print errors only
  -h, --help               this text
)" + std::string("Detection options (image input only):\n") + detect_options_usage(27) + R"(
Output: progress on stderr, a summary on stdout. The four files appear together or not
at all: on any failure nothing is written.

Exit status:
  0  the model was written
  1  bad input (dataset, truth file, images) or the fit failed, the message naming the
     input; or a failed write, or another run holds the lock (.MODEL.carm.lock)
  2  usage error (bad or missing option), or an output path refused before any work:
     one that would replace an input, two outputs on one file, a folder, a missing folder
  4  the fit ran but the quality gate refused it (the message gives the figures and the
     likeliest causes); nothing was written; --accept-poor-fit writes it anyway
  130, 143  interrupted by SIGINT, SIGTERM: the older files are as they were
)";
}

}  // namespace carm::fit
