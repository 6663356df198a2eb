// Wire crossings in a smoothed X-ray image: candidates from the Hessian, the ring test
// that finds a crossing's two wire directions, and the sub-pixel position from two local
// line fits. Internal to carm_detect (detect.cpp runs the pipeline, docs/detection.md
// steps 2, 3 and 5).
#pragma once

#include <Eigen/Core>
#include <opencv2/core.hpp>
#include <vector>

#include "geometry/geometry.hpp"  // kPi, kDegToRad

namespace carm::fit::detail {

// The images the detection stages read (flatten.hpp makes them), wires dark.
struct WireImage {
  cv::Mat g;                      // CV_32F, smoothed: the sub-pixel fits read it
  cv::Mat flat;                   // CV_32F, g - background: candidates, ring test, dots
  cv::Mat exposed;                // CV_8U, 0 behind shutters: no profile reads there
  double w = 3;                   // projected wire width, px
  double sig_g = 1;               // noise sigma of g
  double blur_sigma = 1;          // the Gaussian that made g from the image, px
  double blur_gain = 1;           // noise sigma of g / noise sigma of the image
  bool quanta = false;            // g > 0 everywhere: transmitted quanta (raw X-ray)
  bool lax_ends = false;          // profile ends need only match (a wire wider than w)
  double min_contrast_sigma = 4;  // a wire must be this many sigmas below its background
};

// One crossing (a node of the grid once linked).
struct Node {
  Eigen::Vector2d x;
  Eigen::Vector2d e[2];  // unit directions of the two wires
  double depth = 0;      // arm darkness below the local background
  double base = 0;       // the background level around the node in the image its fits read
                         // (ring_test: `flat`); fit_wire uses it when there is no plane
  // The background of g around `bg_origin` as level + gradient . (q - bg_origin).
  Eigen::Vector3d bg_plane = Eigen::Vector3d::Zero();
  Eigen::Vector2d bg_origin = Eigen::Vector2d::Zero();
  bool has_bg_plane = false;
  double rms = 0;                  // local line-fit residual
  double prof_sigma = 0;           // second moment of the wire profile, px
  int link[4] = {-1, -1, -1, -1};  // neighbour along +e0, -e0, +e1, -e1
  bool assigned = false;
  int gi = 0, gj = 0;
  // Oriented frame in grid coordinates (zero until the walk assigns the node).
  Eigen::Vector2d ua = Eigen::Vector2d::Zero(), ub = Eigen::Vector2d::Zero();
};

// Bilinear sample of a CV_32F image; clamps at the border.
inline float sample(const cv::Mat& g, double x, double y) {
  x = x < 0 ? 0 : (x > g.cols - 1.001 ? g.cols - 1.001 : x);
  y = y < 0 ? 0 : (y > g.rows - 1.001 ? g.rows - 1.001 : y);
  const int x0 = int(x), y0 = int(y);
  const float ax = float(x - x0), ay = float(y - y0);
  const float* r0 = g.ptr<float>(y0);
  const float* r1 = g.ptr<float>(y0 + 1);
  return (1 - ay) * ((1 - ax) * r0[x0] + ax * r0[x0 + 1]) +
         ay * ((1 - ax) * r1[x0] + ax * r1[x0 + 1]);
}

double median(std::vector<double> v);

// The element of rank k (0-based, ascending) of `v`, as std::nth_element would place it, for
// a k near the top (a 95th - 99.5th percentile): the values above a threshold taken from
// every 32nd element are selected alone, so the full array is scanned once, not partitioned.
// Reorders `v`. `v` must not be empty and k < v.size().
float upper_rank(std::vector<float>* v, size_t k);

// The ring test: the two wire directions through a candidate at `x`, or false.
bool ring_test(const WireImage& c, Eigen::Vector2d x, Node* out);

// Fits the centre line of wire `which` of `n` from cross-section centroids at distances
// r1..r2 on both sides: point + direction, the centroids' rms about the line and the
// profile's second moment. False if too few profiles are usable. `sides`: 0 = both arms,
// +1 = only along +e[which], -1 = only along -e[which] (a wire that ends at the crossing).
bool fit_wire(const WireImage& c, const Node& n, int which, double r1, double r2,
              Eigen::Vector2d* pt, Eigen::Vector2d* dir, double* rms, double* psig, int sides = 0);

// Intersection of two lines (point, unit direction); false when they are within ~11 degrees.
bool intersect(const Eigen::Vector2d& p1, const Eigen::Vector2d& d1, const Eigen::Vector2d& p2,
               const Eigen::Vector2d& d2, Eigen::Vector2d* x);

// Fits the node's background plane in g to the four cell interiors around it, within
// `extent` px along each wire and clear of both. Without it, profiles use `base`.
bool fit_background(const WireImage& c, Node* n, double extent);

// Refines a node's position and directions from two local line fits; r2_0 and r2_1 limit
// the reach along each wire. False (node unchanged or partly moved) if a fit fails.
bool refine(const WireImage& c, Node* n, double r2_0, double r2_1);

// The diameter of the wire through `mid` along `dir` from the full width at half maximum
// of its profile in `flat` (out to `half` px each side), the blur taken out; NaN if the
// profile shows no single clear dip.
double wire_diameter(const WireImage& c, const Eigen::Vector2d& mid, const Eigen::Vector2d& dir,
                     double half);

struct Candidates {
  std::vector<Node> nodes;  // candidates that passed the ring test
  int count = 0;            // Hessian maxima tried
};

Candidates find_crossings(const WireImage& c);

}  // namespace carm::fit::detail
