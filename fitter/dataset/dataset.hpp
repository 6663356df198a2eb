// A calibration dataset in memory: the phantom's control points and, for each view, the
// console's (alpha, beta, SID) and the detected image points. The file format is
// docs/dataset-format.md; read_dataset / write_dataset implement it.
#pragma once

#include <Eigen/Core>
#include "geometry/readout.hpp"
#include <cstddef>
#include <map>
#include <stdexcept>
#include <string>
#include <vector>

namespace carm::fit {

// How a view was taken (docs/dataset-format.md). Plate-on-detector views share no world
// frame with the motion views: the plate moves with the detector (MODEL.md (28)-(31)).
enum class Setup { Motion, PlateOnDetector };

struct ImagePoint {
  int id = 0;           // control-point id, a key of Dataset::phantom
  double u = 0, v = 0;  // px, centre of the top-left pixel at (0, 0)
};

// How a view's points were undistorted before the fit (docs/dataset-format.md,
// views[j].dewarp): by the dewarp plate's image of the same position (carm-detect
// --dewarp-plate). Empty method: not recorded.
struct ViewDewarp {
  std::string method;       // "" or "plate"
  std::string plate;        // the plate file, relative to the dataset file
  std::string plate_image;  // the plate image of this position, relative to the dataset file
  int degree = 0;           // the polynomial's degree, chosen by cross-validation (2..12)
  double cv_rms_px = 0;     // its cross-validated residual over the plate's points
  int plate_points = 0;     // the plate points it was fitted to
};

struct DatasetView {
  double alpha_deg = 0, beta_deg = 0, sid_mm = 0;
  Setup setup = Setup::Motion;
  std::vector<ImagePoint> points;
  std::string image;  // optional path of the view's image, relative to the dataset file
  ViewDewarp dewarp;  // optional record of the view's dewarp
};

struct Dataset {
  int width = 0, height = 0;               // image size, px
  double pixel_spacing_mm = 0;             // detector pixel pitch; 0 when the file does not say
  Readout readout = Readout::Proper;       // image.readout: how the detector reads the image out
  // Set by in_proper_frame only: the read-out the points were flipped from (the file's
  // image.readout); the points are then proper and `readout` is Proper.
  Readout flipped_from = Readout::Proper;
  std::map<int, Eigen::Vector3d> phantom;  // id -> X, Y, Z in mm, phantom frame
  std::vector<DatasetView> views;
  std::string device, phantom_name;  // free text, copied into the blob's metadata
  bool dewarped = false;  // the points were undistorted (carm-detect --dewarp) before the fit
  std::string path;       // where it was read from ("" when built in memory)
  std::vector<std::string> warnings;  // filled by read_dataset
};

// What the reader accepts (docs/dataset-format.md, "Limits"): a bigger file is refused
// before it is read, a longer string or deeper nesting by its JSON path. Values under unknown
// keys are checked but never copied, so memory stays about the file size plus what is used.
constexpr std::size_t kDatasetMaxFileBytes = std::size_t{64} << 20;
constexpr std::size_t kDatasetMaxStringBytes = 4096;  // any string or key (image paths)
constexpr int kDatasetMaxDepth = 32;                  // nested arrays and objects

// Bad input: the message names the file, the view index and the field.
struct DatasetError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

Dataset read_dataset(const std::string& path);  // throws DatasetError
// read_dataset in two steps, for a caller that also needs the bytes (carm-fit hashes them):
// the file's bytes, unparsed (DatasetError "<path>: cannot open: ..."), and read_dataset on
// text already read, `path` naming it in errors and in Dataset::path. dataset_json.hpp
// splits the parse further for a caller that inspects the JSON tree first.
// read_dataset_text refuses a file above kDatasetMaxFileBytes before reading it.
// parse_dataset takes the text by value: it blanks unknown keys' values in it before parsing.
std::string read_dataset_text(const std::string& path);
Dataset parse_dataset(std::string text, const std::string& path);
// The checks that need only the file (docs/dataset-format.md, "Physical ranges"), run by
// dataset_from_json; exposed for datasets built from images (carm-fit on a folder): refuses
// by field with DatasetError naming d.path, unwraps angles given in 0..360 and warns about
// views given twice (into d.warnings). A view without points skips the point checks, an
// empty phantom the phantom checks.
void check_dataset_physics(Dataset& d);
// Writes atomically (temporary file, then rename); throws DatasetError on failure.
void write_dataset(const Dataset& d, const std::string& path);

// The dataset with every view's points flipped from d.readout into the proper frame
// (u right, v down: MODEL.md), d.readout recorded in flipped_from: what the fit works on,
// so that the model stays a proper camera. A proper dataset comes back unchanged.
Dataset in_proper_frame(const Dataset& d);

// Added for the simulator and the tools (docs/dataset-format.md):
const char* setup_name(Setup s);  // "motion" or "plate-on-detector"
// The file's text as write_dataset writes it; throws DatasetError (naming
// `path_for_errors`) on a non-finite number.
std::string dataset_to_json(const Dataset& d, const std::string& path_for_errors);

}  // namespace carm::fit
