#include "detect/volume_view.hpp"

#include <algorithm>

#include "detect/dewarp_points.hpp"

namespace carm::fit {

BlobOptions volume_blob_options(const BeadPhantom& phantom, const BeadViewHint& hint,
                                const BlobOptions& given) {
  BlobOptions o = given;
  if (!(hint.pixel_pitch_mm > 0) || phantom.beads.empty()) return o;
  double dmin = 1e300, dmax = 0;
  for (const Bead& b : phantom.beads) dmin = std::min(dmin, b.diameter_mm), dmax = std::max(dmax, b.diameter_mm);
  if (o.min_diameter_px == 0) o.min_diameter_px = std::max(2.5, dmin * 1.05 / hint.pixel_pitch_mm / 1.5);
  if (o.max_diameter_px == 0) o.max_diameter_px = std::max(o.min_diameter_px, 1.5 * dmax * 2.5 / hint.pixel_pitch_mm);
  return o;
}

VolumeViewDetection detect_volume_view(const cv::Mat& image, const BeadPhantom& phantom,
                                       const BeadViewHint& hint, const VolumeViewOptions& opt) {
  // Auto polarity is decided by the labels, not by the blob counts: with 18 beads, the
  // wrong polarity's noise specks can outnumber them. Dark (raw X-ray) first; bright only
  // when dark labels nothing.
  VolumeViewDetection out;
  BlobOptions bo = volume_blob_options(phantom, hint, opt.blobs);
  const bool both = bo.polarity == BlobPolarity::Auto;
  for (BlobPolarity pol : {BlobPolarity::Dark, BlobPolarity::Bright}) {
    if (!both && pol != bo.polarity) continue;
    BlobOptions o = bo;
    o.polarity = pol;
    VolumeViewDetection d;
    d.blobs = detect_blobs(image, o);
    if (opt.dewarp) detail::apply_plate_dewarp(&d.blobs.blobs, *opt.dewarp);
    d.match = match_beads_3d(d.blobs.blobs, phantom, hint, opt.match);
    const bool first = pol == BlobPolarity::Dark || !both;
    if (first || d.match.ok) out = std::move(d);
    if (out.match.ok) break;
  }
  ViewDetection& v = out.view;
  v.n_candidates = int(out.blobs.blobs.size());
  v.wires_dark = out.blobs.dark;
  if (!out.match.ok) {
    v.reason = out.match.reason;
    if (out.blobs.n_overlapping > 0)
      v.reason += " [" + std::to_string(out.blobs.n_overlapping) + " touching blobs refused by the detector]";
    return out;
  }
  std::vector<double> fwhm;
  double sigma = 0;
  for (const BeadLabel& l : out.match.labels) {
    const Blob& b = out.blobs.blobs[l.blob];
    DetectedPoint p;
    p.id = l.bead_id;
    p.u = b.u, p.v = b.v;
    p.fit_rms_px = b.quality;
    v.points.push_back(p);
    sigma += b.quality / double(out.match.labels.size());
    fwhm.push_back(b.diameter_px);
  }
  std::nth_element(fwhm.begin(), fwhm.begin() + fwhm.size() / 2, fwhm.end());
  v.ok = true;
  v.local_fit_rms_px = sigma;
  v.homography_rms_px = out.match.rms_px;
  v.wire_diameter_px = fwhm[fwhm.size() / 2];
  v.coverage = double(v.points.size()) / double(phantom.beads.size());
  return out;
}

ViewDetection detect_volume_frame(const cv::Mat& frame, const BeadPhantom& phantom,
                                  const DetectOptions& opt, const ImageMeta& meta) {
  ViewDetection v;
  BeadViewHint hint;
  hint.sid_mm = meta.sid_mm;
  hint.pixel_pitch_mm = meta.has_spacing ? meta.pixel_spacing_mm : opt.pixel_pitch_mm;
  hint.width = frame.cols, hint.height = frame.rows;
  if (!(hint.sid_mm > 0)) {
    v.reason = "no SID: a 3-D phantom's labeller needs the view's SID (DICOM (0018,1110), --sid or --angles-from)";
    return v;
  }
  if (!(hint.pixel_pitch_mm > 0)) {
    v.reason = "no pixel pitch: a 3-D phantom's labeller needs it with the SID (DICOM (0018,1164), "
               "or --angles-from a dataset with pixel_spacing_mm)";
    return v;
  }
  VolumeViewOptions vo;
  v.reason = detail::refused_plate_dewarp(opt);
  if (!v.reason.empty()) return v;
  if (opt.plate_dewarp) vo.dewarp = &opt.plate_dewarp->dewarp;
  // The wire options mean the same here: the beads attenuate.
  vo.blobs.polarity = opt.polarity_from_image ? BlobPolarity::Auto
                      : opt.wires_dark        ? BlobPolarity::Dark
                                              : BlobPolarity::Bright;
  return detect_volume_view(frame, phantom, hint, vo).view;
}

}  // namespace carm::fit
