// Blob detection: the centres of beads, spheres and holes in an X-ray image (blob.hpp), in
// either polarity, for the bead-plate, 3-D bead and dewarp-plate labellers.
// docs/detection.md, "Blobs", describes the method and what it measured.
//
// Method, O(pixels): a smooth background (a coarse median of the image pyramid) is
// subtracted, the residual is thresholded at min_contrast_sigma noise sigmas and split into
// connected components; each component of the allowed size and round shape is refined by
// a background-corrected centroid over a disc window that is kept symmetric about the
// estimate (iterated to a fixed point), with a plane fitted to a ring around the window as
// the local background. A radially symmetric profile (a sphere's blurred chord profile, a
// hole) has its centroid at its centre whatever the profile, so the estimate is unbiased
// for any bead size and blur; noise adds variance only.
//
// Overlap: blobs whose masks touch (one component, elongated or too large) and blobs
// whose window reaches another blob are refused and counted, never merged into one
// centre. Blobs whose window or ring leaves the image are refused too.
#pragma once

#include <opencv2/core.hpp>
#include <vector>

#include "detect/blob.hpp"

namespace carm::fit {

enum class BlobPolarity { Auto, Dark, Bright };

struct BlobOptions {
  // Dark: blobs attenuate more than their surroundings (raw X-ray of steel beads). Bright:
  // the other way (a display-inverted image, holes in a plate). Auto: both are tried and
  // the polarity with more accepted blobs is kept.
  BlobPolarity polarity = BlobPolarity::Auto;
  // The apparent diameter (profile FWHM, px) a blob may have; 0 = automatic (then a second
  // pass sizes the background to 1.6 times the largest blob found): 2.5 px and a
  // sixteenth of the image's smaller side, at least 64 px (and at most half the side).
  double min_diameter_px = 0, max_diameter_px = 0;
  double min_contrast_sigma = 5;  // the mask's threshold, in noise sigmas of the smoothed residual
  // A component whose moment ellipse is more elongated than this (major / minor axis) is
  // taken for touching blobs and refused. A sphere's perspective shadow stays below 1.15
  // at any practical incidence.
  double max_elongation = 1.35;
  // Throws std::invalid_argument naming the bad option.
  void validate() const;
};

struct BlobDetection {
  std::vector<Blob> blobs;  // accepted blobs, in raster order of their components
  bool dark = true;         // the polarity used
  double noise_sigma = 0;   // the smoothed residual's noise, image units
  int n_components = 0;     // mask components seen (in the polarity used)
  int n_wrong_size = 0;     // outside the diameter range (or specks below it)
  int n_overlapping = 0;    // refused: touching another blob (one elongated component, or
                            // another blob inside the window)
  int n_at_border = 0;      // refused: the window or its background ring leaves the image
  int n_uneven = 0;         // refused: the background ring is not a plane (an edge crosses it)
  int n_faint = 0;          // refused: the refined central value is within min_contrast_sigma
                            // of the ring's noise (a speck or an edge's corner)
  // Per-view quality: the median of the blobs' estimated centre sigmas, px (0 when none).
  double quality = 0;
};

// One grey image (CV_8U, CV_16U, CV_16S or CV_32F, one channel). Throws
// std::invalid_argument for another type or bad options.
BlobDetection detect_blobs(const cv::Mat& image, const BlobOptions& opt);

}  // namespace carm::fit
