#include "detect/dewarp_points.hpp"

#include <vector>

namespace carm::fit::detail {

bool dewarp_labelled_points(ViewDetection* det, const std::map<int, Eigen::Vector3d>& points,
                            int width, int height, const DewarpOptions& opt) {
  std::vector<Eigen::Vector2d> bxy, im;
  for (const DetectedPoint& p : det->points) {
    const Eigen::Vector3d& X = points.at(p.id);
    bxy.emplace_back(X.x(), X.y());
    im.emplace_back(p.u, p.v);
  }
  det->dewarp = fit_dewarp(bxy, im, width, height, opt);
  if (!det->dewarp.ok) {
    det->reason = det->dewarp.reason;
    det->points.clear();
    return false;
  }
  std::vector<DetectedPoint> kept;
  for (size_t k = 0; k < det->points.size(); ++k) {
    if (!det->dewarp.inlier[k]) continue;
    DetectedPoint p = det->points[k];
    p.u = det->dewarp.undistorted[k].x();
    p.v = det->dewarp.undistorted[k].y();
    kept.push_back(p);
  }
  det->points = kept;
  return true;
}

std::string refused_plate_dewarp(const DetectOptions& opt) {
  if (!opt.plate_dewarp || opt.plate_dewarp->ok) return "";
  return "the dewarp plate's image of this position was refused: " + opt.plate_dewarp->reason;
}

}  // namespace carm::fit::detail
