// X-ray image renderer: images of a board (board/board.hpp) under a known 3x4 projection,
// for testing the detector against truth. Per detector sample, the ray from the source is
// intersected with the board plane analytically; wires are round rods (exact chord length
// through a cylinder at any incidence) or flat bars of square cross-section (exact chord
// through the box), dots are discs (thickness / cos of incidence), the substrate a slab.
// Beer-Lambert attenuation, Gaussian focal-spot + detector blur, then Poisson quantum
// noise on the blurred signal, then quantisation to 8..16 bits (optionally inverted).
// Optional image-intensifier field (Intensifier): circular field, pincushion and
// S-distortion, rendered by an inverse map per sample (output position -> undistorted
// position -> ray), so the geometry stays exact. Optional collimator (lead shutters around a centred open
// rectangle) and background clutter (smooth anatomy-like field, a table slab, straight
// high-contrast bars), both off by default. Not modelled: scatter, heel effect.
#pragma once

#include <cmath>
#include <cstdint>
#include <opencv2/core.hpp>
#include <stdexcept>

#include "board/board.hpp"
#include "model/model.hpp"
#include "xray_sim/intensifier_high_order.hpp"

namespace carm::fit {

// Image-intensifier distortion of one view: an undistorted (pinhole) point p is seen at
//   D(p) = c + (1 + k1 rho^2 + k2 rho^4) Rot(s rho^2) (p - c),  rho = |p - c| / scale,
// and outside the circle of radius field_radius (px, about the image centre, measured in
// the output image) the image is dark. With high.enabled the image point is then moved on
// by the high-order field: D(p) + delta(D(p)) (intensifier_high_order.hpp).
struct Intensifier {
  bool enabled = false;
  double cx = 0, cy = 0, k1 = 0, k2 = 0, s = 0, scale = 1, field_radius = 0;
  HighOrderDistortion high;  // off: the 5-term D alone
  static constexpr double kDark = 0.03;  // signal outside the field
};

// The view's distortion as it varies with orientation (the Earth's field bends the
// electrons differently as the C-arm turns):
//   k1 = 0.035 + 0.010 sin(alpha) - 0.006 sin(beta),  k2 = 0.004,
//   s  = 0.012 + 0.015 sin(beta) + 0.008 sin(alpha)  (rad at rho = 1),
//   centre = image centre + (3 + 2 sin(alpha), -2 + 1.5 sin(beta)) px,
//   scale = min(W, H) / 2, field radius 0.48 min(W, H).
Intensifier intensifier_for_view(double alpha_deg, double beta_deg, int width, int height);
// The same with k1, k2 and s scaled by kRealisticLowOrder and the high-order field of
// high_order_for_view on top (carm-xray-sim --intensifier-high-order): the strength of a
// real intensifier (one homography leaves about 2 px rms, the 5-term model about 0.5).
constexpr double kRealisticLowOrder = 0.75;
Intensifier realistic_intensifier_for_view(double alpha_deg, double beta_deg, int width,
                                           int height);
// The field's signal gain at output pixel (u, v): 1 inside, kDark outside, a 1.5 px soft
// edge at field_radius about the image centre.
double intensifier_field_gain(const Intensifier& d, int width, int height, double u, double v);
// One sample's transmission at output position (u, v) behind the intensifier ii (a flat
// panel when disabled): exp(-mu_l(p)) at the undistorted position p, times the field's
// gain; mu_l(p) (a callable, Eigen::Vector2d -> double) is the line integral of the ray
// through p. Outside the field it is the dark surround, without a ray.
template <class LineIntegral>
double sample_through_intensifier(const Intensifier& ii, int width, int height, double u,
                                  double v, const LineIntegral& mu_l);
// D (with the high-order field when enabled) and its inverse (Newton) for the renderer.
Eigen::Vector2d intensifier_distort(const Intensifier& d, const Eigen::Vector2d& undistorted);
Eigen::Vector2d intensifier_undistort(const Intensifier& d, const Eigen::Vector2d& distorted);

// The wires' cross-section. Round: a cylinder of diameter width_mm. Flat: a rectangular
// bar width_mm wide and width_mm high (flat top and bottom, parallel to the board), its
// centre on the board plane like the round wire's axis. Either way crossing wires
// interpenetrate (their attenuations add).
enum class WireProfile { Round, Flat };

struct XrayOptions {
  int width = 1024, height = 1024;  // px
  int supersample = 3;              // samples per pixel along each axis (>= 1)
  // Mean quanta per pixel with nothing in the beam; each pixel's count is drawn from a
  // Poisson law of mean photons * (blurred transmission); 0 = no noise.
  double photons = 20000.0;
  double focal_blur_px = 0.4;       // Gaussian sigma at the detector, px
  double detector_blur_px = 0.5;    // Gaussian sigma, px
  int bits = 14;                    // output range 0 .. 2^bits - 1 (8..16)
  double full_scale = 0.9;          // unattenuated signal as a fraction of the range
  std::uint64_t seed = 1;           // noise stream
  WireProfile wire_profile = WireProfile::Round;
  // true: the stored value is 2^bits - 1 - v (wires bright, as a display image), applied
  // after quantisation so it is the exact complement of the image with invert = false.
  bool invert = false;
  Intensifier intensifier;          // disabled: a flat panel
  // Collimator: open centred rectangle of this fraction of width and height, 0 = none.
  // Outside it the beam keeps kCollimatorTransmission, with a linear penumbra of
  // kCollimatorPenumbraPx.
  double collimate = 0;
  // Clutter amplitude A (attenuation units, mu * length), 0 = none. Multiplied into the
  // transmission before blur and noise, from a stream seeded by `seed`:
  //  - kClutterBlobs Gaussian blobs, sigma 20..150 px, random weights, the sum scaled so
  //    its maximum is A;
  //  - a table slab: A (0.25 + 0.5 t), t in 0..1 along a random direction (a gradient);
  //  - 2..3 straight round bars (catheter / rail) 5..15 px wide, random position and
  //    angle, at least 0.6 of the image diagonal long, peak 2 A at the axis.
  double clutter = 0;
  bool clutter_bars = true;  // false: blobs and table only
  static constexpr double kCollimatorTransmission = 0.05;
  static constexpr double kCollimatorPenumbraPx = 2.0;
  static constexpr int kClutterBlobs = 36;
  // Throws std::invalid_argument naming the bad option.
  void validate() const;
};

// One image (CV_16U, or CV_8U when bits == 8) of `board` seen through P (world mm ->
// homogeneous px, pixel centre (0,0) at the top-left). The board must lie in front of the
// source. Throws std::invalid_argument for bad options or a degenerate P.
cv::Mat render_xray(const Board& board, const Mat34& P, const XrayOptions& opt);

// The common last stage of every renderer: the transmission image (CV_32F, 1 = nothing in
// the beam; the supersampled geometry done) blurred by hypot(focal, detector), counted as
// Poisson quanta and quantised to opt.bits, optionally inverted.
cv::Mat expose_and_quantise(cv::Mat intensity, const XrayOptions& opt);

// The noise-free, unblurred line integral sum(mu * length) along the ray through pixel
// (u, v) (single ray, no supersampling): for tests of the geometry.
double xray_line_integral(const Board& board, const Mat34& P, double u, double v,
                          WireProfile profile = WireProfile::Round);

// The collimator's transmission at pixel (u, v) (1 inside, kCollimatorTransmission far
// outside; 1 everywhere when opt.collimate == 0), for tests.
double collimator_transmission(const XrayOptions& opt, double u, double v);
// True when (u, v) lies in the collimator's open field shrunk by `margin_px` (everywhere
// when there is no collimator).
bool in_open_field(const XrayOptions& opt, double u, double v, double margin_px);

template <class LineIntegral>
double sample_through_intensifier(const Intensifier& ii, int width, int height, double u,
                                  double v, const LineIntegral& mu_l) {
  if (!ii.enabled) return std::exp(-mu_l(Eigen::Vector2d(u, v)));
  const double gain = intensifier_field_gain(ii, width, height, u, v);
  if (gain <= Intensifier::kDark) return gain;
  return std::exp(-mu_l(intensifier_undistort(ii, Eigen::Vector2d(u, v)))) * gain;
}

}  // namespace carm::fit
