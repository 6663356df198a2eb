// carm-fit's image path. A folder of images (DICOM, PNG, TIFF), or a dataset whose views
// name an image and carry no points, goes through control-point detection (fitter/detect)
// before the fit, so a service engineer can hand carm-fit what the console exported.
#pragma once

#include "dataset/dataset.hpp"
#include "dataset_input.hpp"
#include "detect/detect.hpp"
#include "util/sha256.hpp"

#include <string>
#include <vector>

namespace carm::fit {

struct ImageInput {
  std::vector<std::string> files;           // one per view (a multi-frame DICOM: per frame)
  std::vector<DetectGeometry> geometry;     // NaN: from the file's DICOM tags
  Sha256Digest digest{};                    // over the image files, in order
  std::string skipped;  // the folder's other files and why (skipped_files_line), or ""
};

// True (and `in` filled) when `path` is a folder: its images told by content
// (list_image_folder), the rest listed in `in->skipped`. Throws DatasetError naming the
// folder when it holds no image files.
bool find_image_folder(const std::string& path, ImageInput* in);
// The views of an image-only dataset (read_dataset_input), in order.
ImageInput image_input_from_views(const std::vector<ImageView>& views);

// Detects every image with the board (`phantom_path`, or the paper's default board when
// empty) and the detection options of the command line. Prints one line per image unless
// quiet, prefixed with `tool` (the program's name). Views without a usable board are left out with a warning in the dataset; too
// few left is an error of the fit, not of this. When no view is usable, throws
// DatasetError with refusal_summary (the most common refusal and what to try).
Dataset detect_image_input(const ImageInput& in, const std::string& phantom_path,
                           const DetectOptions& opt, bool quiet, const char* tool);

}  // namespace carm::fit
