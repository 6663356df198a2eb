// The dataset file carm-fit was given, read once: its bytes are hashed for the blob's META
// and parsed once; the parsed tree tells whether the views are image-only (then carm-fit
// detects the points first) and otherwise becomes the Dataset.
#pragma once

#include <limits>
#include <string>
#include <vector>

#include "dataset/dataset_json.hpp"
#include "util/sha256.hpp"

namespace carm::fit {

// A view that names an image and carries no points. NaN where the view gives no value.
struct ImageView {
  std::string file;  // the image's path, resolved against the dataset file's folder
  double alpha_deg = kUnknown, beta_deg = kUnknown, sid_mm = kUnknown;
  static constexpr double kUnknown = std::numeric_limits<double>::quiet_NaN();
};

struct DatasetInput {
  Sha256Digest file_digest{};          // SHA-256 of the file's bytes
  json::Tree json;                     // the parsed file, not yet checked against the format
  std::vector<ImageView> image_views;  // filled only when every view is image-only
};

// Throws DatasetError naming the file when it cannot be read or is not JSON, or when an
// image-only view names an image that does not exist.
DatasetInput read_dataset_input(const std::string& path);

}  // namespace carm::fit
