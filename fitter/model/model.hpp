// The calibrated C-arm model as the fitter holds it, and the Eigen reference evaluation
// of docs/blob-format.md section 5. The runtime's tests compare against this code, so it
// is written for clarity, not speed.
#pragma once

#include "geometry/geometry.hpp"
#include "geometry/readout.hpp"

#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace carm::fit {

// Numbers fixed by docs/blob-format.md; they never change meaning.
enum class ModelKind : std::uint32_t { M1 = 1, M2 = 2, M3 = 3, Dumay = 4, PerView = 5, Flex = 6 };
enum class FocalKind : std::uint32_t { Fixed = 1, LinearSid = 2 };

const char* model_kind_name(ModelKind kind);  // "m1", "m2", "m3", "dumay", "per-view", "flex"

// The kinematic chain of MODEL.md (4)-(8): T_w_cam = E0 * Ealpha * Ebeta * Eac.
struct Kinematics {
  Mat3 E0_R = Mat3::Identity();  // rotation of E0 = T_w_ref
  Vec3 E0_t = Vec3::Zero();      // translation of E0, mm
  double r = 800.0;              // source-circle radius, mm
  Vec3 a = Vec3::UnitY();        // alpha axis direction in ref, unit
  Vec3 p = Vec3(0, 0, 800.0);    // a point on the alpha axis in ref, mm
  Mat3 Eac = Mat3::Identity();   // rotation mot -> cam
};

// Rigid 4x4 transforms of the chain; angles in degrees.
Mat4 ealpha(const Kinematics& k, double alpha_deg);
Mat4 ebeta(double r, double beta_deg);
Mat4 T_w_cam(const Kinematics& k, double alpha_deg, double beta_deg);

// u0 or v0 as a bivariate polynomial of total degree `degree` in the normalised angles
// x = (alpha - alpha_c) / alpha_s, y = (beta - beta_c) / beta_s (MODEL.md (24)).
struct AnglePoly {
  int degree = 0;
  double alpha_c = 0.0, alpha_s = 30.0, beta_c = 0.0, beta_s = 30.0;
  std::vector<double> coef = {0.0};  // (degree+1)(degree+2)/2 terms, j = n(n+1)/2 + m

  static int term_count(int degree) { return (degree + 1) * (degree + 2) / 2; }
  double eval(double alpha_deg, double beta_deg) const;
  // The monomials x^(n-m) y^m at (alpha, beta), in coefficient order.
  std::vector<double> basis(double alpha_deg, double beta_deg) const;
};

// The flex terms of MODEL.md ("Beyond the paper: flex"): smooth functions of (alpha, beta)
// that correct the rigid chain for the gantry's bending. Each channel is a linear
// combination of the first n terms of one shared basis.
enum class FlexBasisKind : std::uint32_t { Poly = 1, Gravity = 2 };

// The channels, in storage order. rot: rotation vector of Eflex (rad); t: its translation
// (mm), both in the imaging frame; focal: relative focal change df; aspect: m - 1; skew: s (px).
enum FlexChannel : int {
  kFlexRotX = 0, kFlexRotY, kFlexRotZ, kFlexTX, kFlexTY, kFlexTZ, kFlexFocal, kFlexAspect,
  kFlexSkew, kFlexChannels
};
const char* flex_channel_name(int channel);  // "rot.x" .. "t.z", "focal", "aspect", "skew"
const char* flex_basis_name(FlexBasisKind kind);  // "poly", "gravity" (carm-fit --flex-basis)

struct FlexBasis {
  FlexBasisKind kind = FlexBasisKind::Poly;
  // Poly: total degree 0..6, monomials x^(n-m) y^m in AnglePoly's order and normalisation.
  // Gravity: 0, 1 or 2: 1; gx, gy, gz; gx^2, gy^2, gx gy, gx gz, gy gz (gz^2 = 1 - gx^2 - gy^2
  // is left out), g the unit gravity direction in the source-motion frame.
  int order = 1;
  double alpha_c = 0.0, alpha_s = 30.0, beta_c = 0.0, beta_s = 30.0;  // Poly
  // Gravity: g = Rx(beta)^T Rot(axis, alpha)^T gravity_ref. The axis is the chain's alpha
  // axis at fit time, fixed, so that the basis is a fixed function of the read-outs.
  Vec3 gravity_ref = Vec3::UnitZ();  // unit, ref frame
  Vec3 gravity_axis = Vec3::UnitY();  // unit, ref frame

  static int term_count(FlexBasisKind kind, int order);
  int term_count() const { return term_count(kind, order); }
  std::vector<double> eval(double alpha_deg, double beta_deg) const;  // term_count() values
  std::string term_name(int j) const;  // "1", "x", "y", "x^2", "x y", "gx", "gx gy", ...
};

struct FlexValues {
  Vec3 rot = Vec3::Zero(), t = Vec3::Zero();
  double focal = 0.0, aspect = 0.0, skew = 0.0;
};

using FlexCoefficients = std::array<std::vector<double>, kFlexChannels>;

// The channels' values for basis values `b`: channel c sums coef[c][j] b[j] over its terms;
// by channel index, and as the correction they make.
std::array<double, kFlexChannels> flex_channel_sums(const FlexCoefficients& coef,
                                                    const std::vector<double>& b);
FlexValues flex_values(const FlexCoefficients& coef, const std::vector<double>& b);

struct FlexTerms {
  FlexBasis basis;
  // Channel c uses the first coef[c].size() basis terms (0: the channel is absent).
  FlexCoefficients coef;
  FlexValues eval(double alpha_deg, double beta_deg) const {
    return flex_values(coef, basis.eval(alpha_deg, beta_deg));
  }
};

struct ViewKey {
  double alpha_deg = 0.0, beta_deg = 0.0, sid_mm = 0.0;
};

struct Domain {
  double alpha_min_deg = 0.0, alpha_max_deg = 0.0;
  double beta_min_deg = 0.0, beta_max_deg = 0.0;
  double sid_min_mm = 0.0, sid_max_mm = 0.0;
  double angle_tol_deg = 0.5;  // a query this close to a calibrated view counts as it
  double sid_tol_mm = 0.5;
  std::vector<ViewKey> views;  // the calibrated views, in fit order
};

// One row of a PER_VIEW model: the view's own K and E.
struct PerViewCamera {
  double f = 0.0, u0 = 0.0, v0 = 0.0;
  // K = [[f, skew, u0], [0, f (1 + aspect), v0], [0, 0, 1]]: a flex model's K at the view,
  // held in the fitter's per-view baseline; 0 otherwise (a PER_VIEW blob has neither).
  double aspect = 0.0, skew = 0.0;
  Mat3 R = Mat3::Identity();  // world -> camera
  Vec3 t = Vec3::Zero();
};

struct Metadata {
  std::int64_t created_unix_s = 0;
  std::array<std::uint8_t, 32> dataset_sha256{};
  double rms_px = 0.0, mean_px = 0.0, max_px = 0.0;
  std::uint32_t n_points = 0, n_rejected = 0, seed = 0;
  std::string device, phantom, fitter_version;
};

// MODL flags (docs/blob-format.md 3.1). At most one of the two read-out bits is set.
constexpr std::uint32_t kModelDewarped = 1u;   // the points were dewarped before the fit
constexpr std::uint32_t kModelMirroredU = 2u;  // the detector reads out mirrored in u (1.2)
constexpr std::uint32_t kModelMirroredV = 4u;  // mirrored in v (1.2)
std::uint32_t readout_flags(Readout r);         // 0, kModelMirroredU or kModelMirroredV
Readout readout_of_flags(std::uint32_t flags);  // the read-out bits (MirroredU when both)

struct Model {
  ModelKind kind = ModelKind::M2;
  std::uint32_t flags = 0;  // kModel*: dewarped, read-out mirrored in u or v
  std::uint32_t image_width = 1024, image_height = 1024;
  double pixel_pitch_mm = 0.2;

  Kinematics kin;  // all kinds but PerView

  FocalKind focal_kind = FocalKind::Fixed;
  double f_px = 0.0, sid_cal_mm = 0.0;  // Fixed
  double k_px_per_mm = 0.0, delta_mm = 0.0;  // LinearSid

  AnglePoly u0_poly, v0_poly;  // M2, M3, Dumay, Flex
  FlexTerms flex;              // Flex
  Domain domain;
  std::vector<Eigen::Vector2d> view_pp;  // M1: (u0, v0) of each domain view
  std::vector<PerViewCamera> view_cams;  // PerView: one camera per domain view
  Metadata meta;
};

// Flags of an evaluation; the same bits as the runtime's CARM_FLAG_*.
enum EvalFlags : std::uint32_t {
  kOutsideDomain = 1u << 0,
  kNotCalibratedView = 1u << 1,
};

struct Pose {
  Mat3 K = Mat3::Identity();  // flex: with aspect and skew
  Mat3 R = Mat3::Identity();  // world -> camera
  Vec3 t = Vec3::Zero();
  Mat34 P = Mat34::Zero();  // K [R | t], unscaled
  Vec3 source_w = Vec3::Zero();
  Vec3 detector_centre_w = Vec3::Zero();
  std::uint32_t flags = 0;
};

// BadPose: the flex focal or aspect terms leave fx or fy <= 0 (the runtime's CARM_ERR_BAD_POSE).
enum class EvalStatus { Ok, BadInput, SidNotCalibrated, BadPose };

// docs/blob-format.md section 5, literally. `out` is written only on Ok. A model of a
// mirrored read-out (section 5.10) gives K and P times the image flip F (readout.hpp): the
// camera of the image as read out, with fx (or fy) < 0; R, t, the source and the detector
// centre are the proper camera's.
EvalStatus reference_eval(const Model& m, double alpha_deg, double beta_deg, double sid_mm,
                          Pose* out);

}  // namespace carm::fit
