// One view of a bead plate: blobs (blobs.hpp), labelled (plate_label.hpp), dewarped on
// request as the wire board's points are; the result in the wire board's ViewDetection.
#include <algorithm>

#include "detect/blobs.hpp"
#include "detect/detect.hpp"
#include "detect/dewarp_points.hpp"
#include "detect/plate_label.hpp"

namespace carm::fit {

ViewDetection detect_plate_view(const cv::Mat& image, const BeadPhantom& plate,
                                const DetectOptions& opt) {
  opt.validate();
  ViewDetection det;
  if (image.empty() || image.channels() != 1) {
    det.reason = "not a single-channel image";
    return det;
  }
  det.reason = detail::refused_plate_dewarp(opt);
  if (!det.reason.empty()) return det;
  BlobOptions bo;
  // The wire board's polarity options mean the same here: the beads attenuate.
  bo.polarity = opt.polarity_from_image ? BlobPolarity::Auto
                : opt.wires_dark        ? BlobPolarity::Dark
                                        : BlobPolarity::Bright;
  bo.min_contrast_sigma = std::max(1.0, opt.min_contrast_sigma + 1);
  const BlobDetection blobs = detect_blobs(image, bo);
  det.wires_dark = blobs.dark;
  det.n_candidates = det.n_crossings = int(blobs.blobs.size());
  PlateLabelOptions lo;
  // The wire board's minimum suits hundreds of crossings; a plate of 25 beads seen in part
  // is still labelled from 6 (the labeller's own checks guard the labels).
  lo.min_points = std::max(6, std::min(opt.min_points, int(plate.beads.size()) / 4));
  const PlateLabelling lab = label_plate(blobs.blobs, plate, lo);
  det.n_grid = lab.n_grid;
  det.symmetry = lab.symmetry;
  det.homography_rms_px = lab.homography_rms_px;
  if (!lab.ok) {
    det.reason = lab.reason;
    for (const Blob& b : blobs.blobs) det.points.push_back({-1, b.u, b.v, 0, 0, b.quality});
    return det;
  }
  std::vector<double> diameters;
  const auto X = bead_points(plate);
  for (const PlateLabel& l : lab.labels) {
    const Blob& b = blobs.blobs[size_t(l.blob)];
    det.points.push_back({l.id, b.u, b.v, l.row, l.col, b.quality});
    diameters.push_back(b.diameter_px);
  }
  std::nth_element(diameters.begin(), diameters.begin() + diameters.size() / 2, diameters.end());
  det.wire_diameter_px = diameters[diameters.size() / 2];  // for plates: the median blob's FWHM
  if (opt.dewarp && !detail::dewarp_labelled_points(&det, X, image.cols, image.rows, opt.dewarp_options))
    return det;
  if (opt.plate_dewarp) detail::apply_plate_dewarp(&det.points, opt.plate_dewarp->dewarp);
  double q = 0;
  for (const DetectedPoint& p : det.points) q += p.fit_rms_px / double(det.points.size());
  det.local_fit_rms_px = q;
  det.coverage = double(det.points.size()) / double(plate.beads.size());
  det.ok = int(det.points.size()) >= lo.min_points;
  if (!det.ok) det.reason = "too few beads left after the dewarp";
  return det;
}

ViewDetection detect_phantom_view(const cv::Mat& image, const Phantom& phantom,
                                  const DetectOptions& opt) {
  if (const Board* b = std::get_if<Board>(&phantom)) return detect_view(image, *b, opt);
  return detect_plate_view(image, std::get<BeadPhantom>(phantom), opt);
}

}  // namespace carm::fit
