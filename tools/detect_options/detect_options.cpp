#include "detect_options/detect_options.hpp"

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <map>
#include <utility>

namespace carm::fit {

std::string detect_options_usage(int column) {
  // Each option and its description, one string per line.
  const std::vector<std::pair<std::string, std::vector<std::string>>> rows = {
      {"--wire-width PX",
       {"projected wire width 0.5..100 px (default: estimated from", "each image, 2 - 25 px)"}},
      {"--wires-bright", {"wires brighter than the background (inverted display images)"}},
      {"--wires-dark",
       {"wires darker than the background (raw X-ray); without either,",
        "a DICOM photometric tag decides, else both are tried"}},
      {"--jobs N",
       {"detect the images (and run carm-fit's baselines) on N", "threads, 1..256 (default: one per core); the output is",
        "the same for any N"}},
      {"--dewarp",
       {"image intensifier: fit and remove the distortion per view", "from the crossings "
        "(docs/detection.md); recorded in the output"}},
      {"--readout R",
       {"the detector's read-out: proper, mirrored-u (left-right) or", "mirrored-v (up-down); "
        "default: DICOM (0018,7034) / (0018,7032),", "else proper. A planar board cannot tell: "
        "declare it"}},
  };
  std::string out;
  for (const auto& [flag, lines] : rows) {
    std::string head = "  " + flag;
    head += head.size() + 1 < size_t(column) ? std::string(size_t(column) - head.size(), ' ')
                                             : "\n" + std::string(size_t(column), ' ');
    for (size_t k = 0; k < lines.size(); ++k)
      out += (k == 0 ? head : std::string(size_t(column), ' ')) + lines[k] + "\n";
  }
  return out;
}

bool parse_detect_option(const std::vector<std::string>& args, std::size_t* i,
                         DetectOptions* opt) {
  const std::string& a = args[*i];
  if (a == "--wires-bright" || a == "--wires-dark") {
    opt->wires_dark = a == "--wires-dark";
    opt->polarity_from_image = false;
    return true;
  }
  if (a == "--dewarp") {
    opt->dewarp = true;
    return true;
  }
  if (a == "--readout") {
    if (*i + 1 >= args.size())
      throw DetectOptionError(a + " needs a value: proper, mirrored-u or mirrored-v");
    const std::string& text = args[++*i];
    Readout r;
    if (!parse_readout(text, &r))
      throw DetectOptionError(a + ": expected proper, mirrored-u or mirrored-v, got \"" + text +
                              "\"");
    opt->readout = r;
    return true;
  }
  if (a == "--jobs") {
    if (*i + 1 >= args.size()) throw DetectOptionError(a + " needs a value (a thread count)");
    const std::string& text = args[++*i];
    char* end = nullptr;
    errno = 0;
    const long v = std::strtol(text.c_str(), &end, 10);
    if (text.empty() || *end != '\0' || errno != 0 || v < 1 || v > kMaxJobs)
      throw DetectOptionError(a + ": expected a thread count, 1.." + std::to_string(kMaxJobs) +
                              ", got \"" + text + "\"");
    opt->jobs = int(v);
    return true;
  }
  if (a != "--wire-width") return false;
  if (*i + 1 >= args.size()) throw DetectOptionError(a + " needs a value (px)");
  const std::string& text = args[++*i];
  char* end = nullptr;
  errno = 0;
  const double v = std::strtod(text.c_str(), &end);
  if (text.empty() || *end != '\0' || errno != 0 || !std::isfinite(v) || v < 0.5 || v > 100)
    throw DetectOptionError(a + ": expected a wire width in px, 0.5..100, got \"" + text +
                            "\"");
  opt->wire_width_px = v;
  return true;
}

namespace {

// A refusal without its figures: the text before the first " (", ": " or " [".
std::string refusal_kind(const std::string& reason) {
  size_t end = reason.size();
  for (const char* sep : {" (", ": ", " ["}) end = std::min(end, reason.find(sep));
  return reason.substr(0, end);
}

std::string advice(const std::string& kind, const DetectOptions& opt) {
  const bool grid = kind.find("wire grid") != std::string::npos ||
                    kind.find("contradicts a grid") != std::string::npos ||
                    kind.find("complete cells") != std::string::npos ||
                    kind.find("too few labelled points") != std::string::npos;
  std::string a;
  if (grid) {
    a = opt.wire_width_px > 0
            ? "check --wire-width (the wires' width across, in px, measured on an image)"
            : "measure the wires' width across (px) on an image and pass --wire-width PX";
    a += opt.polarity_from_image
             ? "; is the board in the field, in focus and not hidden?"
             : std::string("; or the polarity is inverted: drop ") +
                   (opt.wires_dark ? "--wires-dark" : "--wires-bright");
  } else if (kind.find("dot") != std::string::npos || kind.find("cells") != std::string::npos) {
    a = "the dots are not read reliably: a higher dose or a sharper image, or check that "
        "--phantom names this board";
  } else if (kind.find("dewarp") != std::string::npos) {
    a = "without --dewarp for a flat panel; with it, the board must fill the field";
  } else {
    a = "see docs/detection.md for this refusal";
  }
  return a;
}

}  // namespace

std::string refusal_summary(const std::vector<ViewDetection>& detections,
                            const DetectOptions& opt) {
  if (detections.empty()) return "";
  std::map<std::string, int> count;
  for (const ViewDetection& d : detections) {
    if (d.ok) return "";
    ++count[refusal_kind(d.reason)];
  }
  auto top = count.begin();
  for (auto it = count.begin(); it != count.end(); ++it)
    if (it->second > top->second) top = it;
  return "no view had a usable board: " + std::to_string(detections.size()) +
         " views refused, most often \"" + top->first + "\" (" + std::to_string(top->second) +
         " of " + std::to_string(detections.size()) + "); try: " + advice(top->first, opt);
}

}  // namespace carm::fit
