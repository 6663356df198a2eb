// read_dataset's parse, split for a caller that looks at the JSON tree before (or instead
// of) checking it against the format: carm-fit asks the tree whether the views are
// image-only, then turns the same tree into a Dataset, so a large file is parsed once.
#pragma once

#include <string>

#include "dataset/dataset.hpp"
#include "util/json_write.hpp"

namespace carm::fit {

// `text` as strict JSON (json/json_strict.hpp, the dataset's limits), not yet checked against
// the format; throws DatasetError "<path>: line L, column C: <field>: what". The values of
// unknown keys are blanked to null in `text` first, so they never enter the tree.
json::Tree parse_dataset_json(std::string text, const std::string& path);
// Checks a parsed file against docs/dataset-format.md: the Dataset, warnings and errors of
// read_dataset (naming `path`, the view index and the field).
Dataset dataset_from_json(const cJSON& root, const std::string& path);

}  // namespace carm::fit
