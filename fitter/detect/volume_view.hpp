// One X-ray image of a 3-D bead phantom (BeadLayout::Volume) -> labelled bead centres:
// the blob detector (blobs.hpp) and the labeller from the anchors (bead_match3d.hpp), in
// the wire board's ViewDetection form so detect_dataset's callers take either.
// docs/detection.md, "3-D bead phantoms".
#pragma once

#include <opencv2/core.hpp>

#include "board/beads.hpp"
#include "detect/bead_match3d.hpp"
#include "detect/blobs.hpp"
#include "detect/detect.hpp"
#include "imageio/imageio.hpp"

namespace carm::fit {

struct VolumeViewOptions {
  // Diameters 0 = from the phantom and the hint (below). Polarity Auto: dark beads first,
  // bright when dark labels nothing (decided by the labels, not by the blob counts).
  BlobOptions blobs;
  BeadMatch3dOptions match;
  // The dewarp plate's polynomial of this position (not owned), or none: the blob centres
  // are undistorted before the labeller fits its pinhole camera; blobs outside the plate's
  // data are left out.
  const PolynomialDewarp* dewarp = nullptr;
};

struct VolumeViewDetection {
  ViewDetection view;   // ok, reason, points (id = bead id), n_candidates = blobs, coverage
  BlobDetection blobs;  // what the blob detector found and refused
  BeadMatch3d match;    // the labeller's figures (inliers, margin, rms, mirrored)
};

// The blob diameter range, when not given: every bead between magnification 1.05 (on the
// detector) and 2.5, at the hint's pitch, with a factor 1.5 either way for blur and
// perspective; the automatic range when the pitch is unknown (0).
BlobOptions volume_blob_options(const BeadPhantom& phantom, const BeadViewHint& hint,
                                const BlobOptions& given);

// image: one grey frame (as detect_blobs). Throws std::invalid_argument for a phantom that
// is not a volume one, bad options or a bad hint (match_beads_3d's rules). In `view`,
// local_fit_rms_px is the labelled blobs' mean centre sigma, homography_rms_px the
// labeller's camera refit rms (a 3-D phantom follows no homography), wire_diameter_px the
// median labelled blob's FWHM.
VolumeViewDetection detect_volume_view(const cv::Mat& image, const BeadPhantom& phantom,
                                       const BeadViewHint& hint, const VolumeViewOptions& opt);

// detect_dataset's frame of a 3-D phantom: the hint from the file's header (the SID, after
// any override; the pitch, else opt.pixel_pitch_mm; the frame's size), the polarity from
// the wire options (a DICOM photometric tag decides, else dark first), the view refused
// with the reason when the SID or the pitch is unknown.
ViewDetection detect_volume_frame(const cv::Mat& frame, const BeadPhantom& phantom,
                                  const DetectOptions& opt, const ImageMeta& meta);

}  // namespace carm::fit
