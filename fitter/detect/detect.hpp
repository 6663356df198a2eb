// Control-point detection in X-ray images of a wire board (board/board.hpp): wire
// crossings to sub-pixel accuracy, the grid's topology from neighbours, and labels from the
// board's dot code. docs/detection.md describes the method and its limits.
//
// Policy: a returned point is never wrongly labelled on purpose. When the labelling is
// ambiguous (the dot code fits two placements too closely, too few cells are seen, the
// grid has contradictions, or the labelled points do not fit one homography) the view is
// rejected with a reason instead.
#pragma once

#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <vector>

#include "board/beads.hpp"
#include "board/board.hpp"
#include "dataset/dataset.hpp"
#include "detect/dewarp.hpp"
#include "detect/plate_dewarp.hpp"

namespace carm::fit {

constexpr int kMaxJobs = 256;  // the most threads --jobs may ask for

struct DetectOptions {
  double wire_width_px = 0;        // projected wire width; 0 = estimated from the image (scale.hpp)
  bool wires_dark = true;          // wires attenuate: darker than the background (raw X-ray)
  bool auto_polarity = true;       // a DICOM photometric tag fixes the polarity (MONOCHROME1 flips)
  // wires_dark is only the first guess: the other polarity is tried when it finds no board
  // (a file without a photometric tag). False: as given (--wires-bright, --wires-dark).
  bool polarity_from_image = true;
  double min_contrast_sigma = 4;   // arm dips must exceed this many noise sigmas
  int min_cells = 16;              // coded cells that must be seen to label a view
  double max_homography_px = 1.5;  // labelled points farther than this from one homography: dropped
  int min_points = 12;             // fewer labelled points: the view is rejected
  // Image-intensifier dewarp (dewarp.hpp), off for flat panels: the labelled points are
  // fitted by D(H(X)) and undistorted; a view whose dewarp is refused is rejected.
  bool dewarp = false;
  DewarpOptions dewarp_options;
  // The dewarp of this view's position from its dewarp-plate image (plate_dewarp.hpp;
  // not owned; null = none): the labelled points inside the plate's reach are undistorted
  // by it, the others dropped; a refused one (ok false) rejects the view with its reason.
  // detect_dataset sets it per file from DetectGeometry.
  const PlateDewarpResult* plate_dewarp = nullptr;
  // Threads detect_dataset detects the files on (0 = one per core, resolve_jobs); the
  // dataset is the same whatever the count.
  int jobs = 0;
  // 3-D bead phantoms: the detector's pixel pitch (mm) for files that do not give one
  // (a PNG; a DICOM file without (0018,1164)); 0 = none. The labeller needs it with the SID
  // for its nominal camera (volume_view.hpp).
  double pixel_pitch_mm = 0;
  // The detector read-out (--readout; the dataset's image.readout): given, it beats the
  // DICOM tags (a note when they disagree); not given, the tags decide (run_readout,
  // imageio.hpp). The points stay as read out; carm-fit flips them.
  std::optional<Readout> readout;
  // Throws std::invalid_argument naming the bad option.
  void validate() const;
};

struct DetectedPoint {
  int id = -1;            // board control-point id (-1 if unlabelled)
  double u = 0, v = 0;    // px, centre of the top-left pixel at (0, 0)
  int gi = 0, gj = 0;     // grid coordinates in the detection's own frame
  double fit_rms_px = 0;  // RMS of the wire-centre residuals of its two local line fits
};

struct ViewDetection {
  bool ok = false;
  std::string reason;                 // why the view was rejected ("" when ok)
  std::vector<DetectedPoint> points;  // labelled points (ok), or unlabelled crossings
  int n_candidates = 0, n_crossings = 0, n_grid = 0, n_cells_seen = 0;
  int n_recovered = 0;  // points added by predict-and-refine (border.hpp), not the ring test
  int code_errors = 0, code_second_best = 0;  // mismatches of the best and second-best placement
  int symmetry = 0;                           // which of the 8 square symmetries the label took
  double local_fit_rms_px = 0;                // mean over points
  double homography_rms_px = 0;               // labelled points vs one board->image homography
  double coverage = 0;                        // fraction of the board's control points found
  double wire_width_px = 0;                   // the width the filters were sized by, px
  double wire_diameter_px = 0;  // the wires' measured diameter (profile FWHM), 0 = too few
  bool wires_dark = true;                     // the polarity used
  DewarpResult dewarp;  // with DetectOptions::dewarp: the fit (points are then undistorted)
};

// Detects and labels one grey image (CV_8U, CV_16U, CV_16S or CV_32F, one channel).
ViewDetection detect_view(const cv::Mat& image, const Board& board, const DetectOptions& opt);

// One view of a bead plate (layout "plate", board/beads.hpp): blobs (blobs.hpp) labelled by
// plate_label.hpp, with the wire board's policy (a wrong label is never returned: the view
// is refused with the reason). The polarity options apply to the beads; points carry the
// plate node in gi, gj (-1, -1 for an off-grid marker) and the blob's centre sigma in
// fit_rms_px; wire_diameter_px is the median bead's FWHM. (plate_view.cpp)
ViewDetection detect_plate_view(const cv::Mat& image, const BeadPhantom& plate,
                                const DetectOptions& opt);
// detect_view or detect_plate_view by the phantom's kind.
ViewDetection detect_phantom_view(const cv::Mat& image, const Phantom& phantom,
                                  const DetectOptions& opt);

// Every image file (PNG/TIFF/DICOM; every frame of a multi-frame DICOM is one view, taken
// with the same angles) -> a dataset of labelled points. Angles/SID from the DICOM tags; a
// file without them is refused by name unless `geometry` supplies them (one entry per
// file, NaN = from the file). Views without a usable board are left out with a message in
// Dataset::warnings naming the file. `progress` (may be null) gets one line per image, in
// file order. The files are detected on opt.jobs threads (OpenCV's own threads off
// meanwhile); the dataset, warnings, lines and errors do not depend on the count.
struct DetectGeometry {
  double alpha_deg, beta_deg, sid_mm;  // NaN = from the file
  const PlateDewarpResult* plate_dewarp = nullptr;  // the file's plate dewarp (not owned), or none
};
Dataset detect_dataset(const std::vector<std::string>& images, const Board& board,
                       const DetectOptions& opt);
Dataset detect_dataset(const std::vector<std::string>& images, const Board& board,
                       const DetectOptions& opt, const std::vector<DetectGeometry>& geometry,
                       void (*progress)(const std::string& line, void* user), void* user,
                       std::vector<ViewDetection>* detections);
// The same for a phantom of any kind (read_phantom): a wire board, a bead plate, or a 3-D
// bead phantom (layout "volume": detect_volume_frame, volume_view.hpp; needs each view's
// SID and the pixel pitch, from the file or DetectOptions::pixel_pitch_mm; --dewarp is
// refused for it, the dewarp being a homography fit).
Dataset detect_dataset(const std::vector<std::string>& images, const Phantom& phantom,
                       const DetectOptions& opt, const std::vector<DetectGeometry>& geometry,
                       void (*progress)(const std::string& line, void* user), void* user,
                       std::vector<ViewDetection>* detections);

// `jobs` threads, or one per core (std::thread::hardware_concurrency, at least 1) for 0.
int resolve_jobs(int jobs);

// A colour overlay: crossings (unlabelled: red, labelled: green with the id every 5th).
cv::Mat draw_detection(const cv::Mat& image, const ViewDetection& det);

}  // namespace carm::fit
