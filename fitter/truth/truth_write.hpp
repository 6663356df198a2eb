// The truth file's writer; its reader is read_truth_json (truth.hpp), and the two keep the
// format together. Format "<producer>-truth", version 1, one JSON object:
//   "format", "version", then the producer's own members (carm-sim: "carm", whose "seed"
//   the reader reads as Truth::seed, and "options"),
//   "views": the views of the dataset, in its order, and "omitted_views": views the producer
//   left out of it (too few points),
//   "holdout" (only when given): the producer's members, then "views" and "omitted_views"
//   of views that are not in the dataset,
//   then the producer's closing members (carm-xray-sim: the rendering conditions).
// Each view: "index" (its place in its list), "alpha_deg", "beta_deg", "sid_mm", "setup"
// ("motion" or "plate-on-detector"), "P" (3x4, rows), "f_px", "u0_px", "v0_px", then the
// producer's own members. Every number the writer writes is exact (%.17g); the producers add
// theirs with util/json_write.hpp's exact numbers.
#pragma once

#include "truth/truth.hpp"

#include <functional>
#include <optional>
#include <string>
#include <vector>

struct cJSON;

namespace carm::fit {

// Adds a producer's own members to an object of the file; empty: none.
using TruthMembers = std::function<void(cJSON* object)>;

struct TruthFileView {
  TruthView view;        // what read_truth_json reads back
  TruthMembers members;  // after the format's own
};

struct TruthViewSet {
  TruthMembers members;                // before "views" (carm-sim: the held-out views' seed)
  std::vector<TruthFileView> views;    // "views"
  std::vector<TruthFileView> omitted;  // "omitted_views"
};

struct TruthFile {
  std::string format = "carm-sim-truth";  // must end in "-truth": the reader checks it
  TruthMembers head;                      // after "format" and "version"
  TruthViewSet views;
  std::optional<TruthViewSet> holdout;
  // Closing members, each entry one or more object members as JSON text
  // ("\"rendering\": {...}"); parsed and checked here, never spliced into the text.
  std::vector<std::string> tail;
};

// The file's text (pretty-printed, a final newline). Throws std::invalid_argument for a
// format without the "-truth" suffix, a tail entry that is not JSON object members, or a
// tail member whose key the file already has; std::runtime_error when out of memory.
std::string truth_file_json(const TruthFile& file);

}  // namespace carm::fit
