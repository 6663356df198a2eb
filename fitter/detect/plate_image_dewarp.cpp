#include "detect/plate_image_dewarp.hpp"

namespace carm::fit {

PlateImageDewarp dewarp_from_plate_image(const cv::Mat& image, const DewarpPlate& plate,
                                         const PlateDewarpOptions& opt) {
  PlateImageDewarp r;
  BlobOptions bo;
  bo.polarity = BlobPolarity::Auto;  // a display image stores the holes dark
  r.blobs = detect_blobs(image, bo);
  std::vector<Eigen::Vector2d> centres;
  for (const Blob& b : r.blobs.blobs) centres.emplace_back(b.u, b.v);
  r.labels = label_lattice(centres, plate.lattice);
  if (!r.labels.ok) {
    r.reason = r.labels.reason + " (" + std::to_string(centres.size()) + " blobs)";
    return r;
  }
  std::vector<Eigen::Vector2d> xy, q;
  for (size_t k = 0; k < centres.size(); ++k)
    if (r.labels.i[k] != LatticeLabels::kUnlabelled) {
      xy.push_back(lattice_position(plate.lattice, plate.pitch_mm, r.labels.i[k], r.labels.j[k]));
      q.push_back(centres[k]);
    }
  r.fit = fit_plate_dewarp(xy, q, image.cols, image.rows, r.blobs.quality, opt);
  r.ok = r.fit.ok;
  r.reason = r.fit.reason;
  return r;
}

}  // namespace carm::fit
