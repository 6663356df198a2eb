// A seeded, reproducible simulator of non-ideal C-arms with known truth (MODEL.md):
// tilted and offset alpha axis, board off the isocentre, tilted detector (optionally rolled
// by 90 degrees), f = k (sid + delta), and a principal point that sags smoothly with the
// orientation but is not a polynomial in the angles. It projects the paper's board
// (27 x 27 crossings at 10 mm) over the paper's orientation grid at any list of SIDs, adds
// Gaussian pixel noise, dropped points and gross outliers, and can add the plate-on-detector
// series that fixes k and delta (MODEL.md (28)-(31)). Optionally the gantry bends under
// gravity (SimCarm::flex, gravity_flex.hpp; off by default).
//
// Reproducibility: all randomness comes from std::mt19937_64 (fully specified by the
// standard) through the hand-written uniform() and Box-Muller normal_pair() below (the
// std distributions differ between standard libraries). Same seed and options -> the same
// draws everywhere and a bit-identical dataset on one platform; across libm versions the
// numbers may differ in the last bits of sin/cos/log.
//
// The chain is implemented here independently of fitter/model (explicit rotations about
// lines) so that tests can compare the two.
#pragma once

#include <cstdint>
#include <map>
#include <random>
#include <string>
#include <vector>

#include "dataset/dataset.hpp"
#include "model/model.hpp"
#include "sim/gravity_flex.hpp"

namespace carm::fit {

// Hand-written distributions over std::mt19937_64 (portable, unlike std::*_distribution).
class SimRng {
 public:
  explicit SimRng(std::uint64_t seed) : gen_(seed) {}
  double uniform();                          // [0, 1), 53 random bits
  double uniform(double lo, double hi);      // [lo, hi)
  double sign();                             // -1 or +1
  void normal_pair(double* z0, double* z1);  // two independent N(0, 1), Box-Muller
 private:
  std::mt19937_64 gen_;
};

struct Orientation {
  double alpha_deg = 0, beta_deg = 0;
};

// The paper's grid (section 4): alpha in {-30..30 step 10} x beta in {-45,-30,-20,-10,0,10,20,30}
// = 56 views, alpha-major. It contains the 8 alpha = 0 views the initialisation needs.
std::vector<Orientation> paper_grid();
// The paper's held-out set of section 4.2: alpha {-25,-15,0,15,25} x beta {-25,-15,15,25}.
std::vector<Orientation> paper_holdout_grid();
// The paper's board: 27 x 27 crossings at 10 mm, ids row-major (id = 27 row + col), centre
// at the origin, X along columns, Y along rows, Z = 0. Units mm.
std::map<int, Vec3> paper_board();
// A 3-D lattice phantom: n x n x n points at `pitch_mm`, centred at `centre`, ids
// n^2 i + n j + k along the world x, y, z. A 3-D phantom shows all 11 DOF of a camera (a
// plane shows 8); tools/import_projtable's default phantom.
std::map<int, Vec3> lattice_phantom(const Vec3& centre, int n, double pitch_mm);

// Principal point in px as a function of the orientation: a constant plus gravity-like
// sag terms (the detector's in-plane component of gravity and its droop), a few px.
//   u0 = cu + su[0] sin a cos b + su[1] sin b + su[2] sin a sin b + su[3] (1 - cos a cos b)
//   v0 = cv + sv[0] sin b + sv[1] sin a cos b + sv[2] sin a sin b + sv[3] (1 - cos a cos b)
struct PrincipalPointSag {
  double cu = 511.5, cv = 511.5;
  double su[4] = {0, 0, 0, 0};
  double sv[4] = {0, 0, 0, 0};
  double u0(double alpha_deg, double beta_deg) const;
  double v0(double alpha_deg, double beta_deg) const;
};

// The plate of the plate-on-detector series, in the imaging frame: parallel to the
// detector, `gap_mm` in front of it (towards the source), rotated in plane by theta and
// shifted by (t1, t2) mm; the C-arm stands still at (alpha, beta).
// Measured with this simulator (default C-arm, 0.1 px, SIDs 900..1200, 50 seeds): solving
// (31) alone recovers k to ~1.6e-3 px/mm but eps and delta only to ~75 mm rms at a 9 mm gap
// (25 mm at 25 mm, 11 mm at 50 mm): m = f/d varies too little with the SID. f(sid) from the
// plate series alone is then off by tens of px; combine it with the motion views' focal lengths.
struct PlateSetup {
  double gap_mm = 8.0;
  double theta_deg = 0.0;
  double t1_mm = 0.0, t2_mm = 0.0;
  double alpha_deg = 0.0, beta_deg = 0.0;
};

// The truth of one simulated C-arm.
struct SimCarm {
  Kinematics kin;               // E0, r, a, p, Eac (MODEL.md (4)-(8))
  double pixel_pitch_mm = 0.4;  // k = 1 / pitch px/mm
  double delta_mm = 0.0;        // SID read-out error: f = k (sid + delta)
  int width = 1024, height = 1024;
  PrincipalPointSag sag;
  PlateSetup plate;
  GravityFlex flex;  // off by default: the rigid chain
  // Provenance, written to the truth file.
  std::uint64_t seed = 0;
  bool randomised = false, roll90 = false;
  std::string name = "default";

  double k_px_per_mm() const { return 1.0 / pixel_pitch_mm; }
  double f(double sid_mm) const { return k_px_per_mm() * (sid_mm + delta_mm); }
  double u0(double alpha_deg, double beta_deg) const { return sag.u0(alpha_deg, beta_deg); }
  double v0(double alpha_deg, double beta_deg) const { return sag.v0(alpha_deg, beta_deg); }
  Mat3 K(double alpha_deg, double beta_deg, double sid_mm) const;
  // Imaging frame -> world, computed from explicit rotations about the two axes.
  Mat4 T_w_cam(double alpha_deg, double beta_deg) const;
  // The TRUE projection (world mm -> homogeneous px) at any orientation and SID.
  Mat34 P(double alpha_deg, double beta_deg, double sid_mm) const;
  // Plate-on-detector series: plate frame mm -> homogeneous px at `sid_mm`.
  Mat34 P_plate(double sid_mm) const;

  // The true camera at (alpha, beta, sid). Rigid (flex off): K() and T_w_cam(). With flex:
  // the source (camera centre) and the detector panel (pixel axes, plane) moved by
  // deflection(); K keeps square pixels and no skew (a rigid flat panel), its f is the
  // source-to-panel distance / pitch and (u0, v0) the foot of the perpendicular from the
  // source, so a panel tilt shows as a principal-point shift of about f x tilt.
  struct Camera {
    Mat3 K = Mat3::Identity();
    Mat4 T_w_cam = Mat4::Identity();       // world <- the flexed imaging frame
    Mat4 panel_motion = Mat4::Identity();  // the panel's rigid motion, in the rigid imaging frame
    Mat4 T_cam_flexed = Mat4::Identity();  // rigid imaging frame <- flexed imaging frame
  };
  Camera camera(double alpha_deg, double beta_deg, double sid_mm) const;
  // Gravity (unit) in the source-motion frame at (alpha, beta), and the deflection it causes.
  Vec3 gravity_mot(double alpha_deg, double beta_deg) const;
  Deflection deflection(double alpha_deg, double beta_deg) const;
  // eps of MODEL.md (30): the plate lies at depth d = sid + eps; eps = delta - gap.
  double plate_eps_mm() const { return delta_mm - plate.gap_mm; }
};

struct RandomCarmOptions {
  bool roll90 = false;            // detector mounted with a 90 degree roll
  bool flip_alpha_sense = false;  // alpha axis along -y instead of +y
};

// A fixed, documented C-arm (the values in sim.cpp), and one drawn from `seed`.
SimCarm default_carm(bool roll90 = false);
// default_carm() bending under gravity: default_gravity_flex(flex_scale) (gravity_flex.hpp).
SimCarm default_flex_carm(double flex_scale = 1.0, bool roll90 = false);
SimCarm random_carm(std::uint64_t seed, const RandomCarmOptions& opt = {});

struct SimOptions {
  std::uint64_t seed = 1;  // the noise / drop / outlier stream (independent of the C-arm's)
  std::vector<double> sids = {1000.0};  // each SID = one full pass over `orientations`
  std::vector<Orientation> orientations = paper_grid();
  double noise_px = 0.1;          // sigma of the isotropic Gaussian pixel noise
  double drop_fraction = 0.0;     // each point is dropped with this probability
  double outlier_fraction = 0.0;  // each kept point becomes a gross outlier with this probability
  double outlier_min_px = 5.0, outlier_max_px = 20.0;  // outlier displacement, random direction
  bool plate_series = false;                           // append the plate-on-detector series
  std::vector<double> plate_sids = {900, 960, 1020, 1080, 1140, 1200};
  std::size_t min_view_points = 6;  // views left with fewer points are omitted (with a warning)
  std::map<int, Vec3> phantom = paper_board();
  std::string phantom_name = "paper-board-27x27-10mm";

  // Throws std::invalid_argument naming the bad option.
  void validate() const;
};

struct SimViewTruth {
  double alpha_deg = 0, beta_deg = 0, sid_mm = 0;
  Setup setup = Setup::Motion;
  Mat34 P = Mat34::Zero();
  double f = 0, u0 = 0, v0 = 0;
  bool flexed = false;           // the C-arm had flex on; then `deflection` holds its state here
  Deflection deflection;         // at the view's orientation (for the plate series: the plate's)
  std::vector<int> outlier_ids;  // ids of the gross outliers in this view
  int n_behind = 0, n_outside = 0, n_dropped = 0;  // points lost, by reason
};

struct SimTruth {
  SimCarm carm;
  SimOptions options;
  std::vector<SimViewTruth> views;    // parallel to Dataset::views
  std::vector<SimViewTruth> omitted;  // views left out for too few points
};

// Projects the phantom through the truth chain and perturbs it. `truth` may be null.
Dataset simulate(const SimCarm& carm, const SimOptions& opt, SimTruth* truth = nullptr);

// The truth file (fitter/truth/truth_write.hpp, read by read_truth_json): every parameter
// of the C-arm, the options, and per view P, f, u0, v0 and the outlier ids. `holdout` (may
// be null) adds the truth of held-out views; `closing_members` (JSON object members as
// text, e.g. carm-xray-sim's rendering conditions) go after the simulator's own.
std::string truth_to_json(const SimTruth& truth, const SimTruth* holdout = nullptr,
                          const std::vector<std::string>& closing_members = {});

}  // namespace carm::fit
