#include "sim.hpp"

#include <cjson/cJSON.h>

#include <cmath>
#include <cstdio>
#include <stdexcept>

#include "truth/truth_write.hpp"
#include "util/json_write.hpp"

namespace carm::fit {

namespace {

// Rotation of v by angle_rad about the unit axis n (Rodrigues' formula, written out).
Vec3 rotate(const Vec3& n, double angle_rad, const Vec3& v) {
  const double c = std::cos(angle_rad), s = std::sin(angle_rad);
  return v * c + n.cross(v) * s + n * (n.dot(v) * (1.0 - c));
}

Mat3 rotation(const Vec3& axis, double angle_deg) {
  const Vec3 n = axis.normalized();
  Mat3 R;
  for (int i = 0; i < 3; ++i) R.col(i) = rotate(n, angle_deg * kDegToRad, Vec3::Unit(i));
  return R;
}

Mat3 rot_z(double angle_deg) {
  return rotation(Vec3::UnitZ(), angle_deg);
}

// E0 = T_w_ref for a board whose origin sits at `board_in_ref` (ref frame, mm), tilted by
// `tilt_deg` about the in-plane direction `tilt_dir_deg`, and turned in plane by `spin_deg`.
void place_board(Kinematics* k, const Vec3& board_in_ref, double tilt_deg, double tilt_dir_deg,
                 double spin_deg) {
  const Vec3 tilt_axis(std::cos(tilt_dir_deg * kDegToRad), std::sin(tilt_dir_deg * kDegToRad), 0.0);
  k->E0_R = rotation(tilt_axis, tilt_deg) * rot_z(spin_deg);
  k->E0_t = -k->E0_R * board_in_ref;  // the board origin maps to world (0, 0, 0)
}

Vec3 alpha_axis(double tilt_deg, double tilt_dir_deg, double sense) {
  // Tilted from +y (or -y) towards the direction tilt_dir in the ref x-z plane.
  const Vec3 towards(std::cos(tilt_dir_deg * kDegToRad), 0.0, std::sin(tilt_dir_deg * kDegToRad));
  const Vec3 tilt_axis = Vec3::UnitY().cross(towards);
  return (sense * rotate(tilt_axis.normalized(), tilt_deg * kDegToRad, Vec3::UnitY())).normalized();
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// Random numbers

double SimRng::uniform() {
  return static_cast<double>(gen_() >> 11) * 0x1.0p-53;
}

double SimRng::uniform(double lo, double hi) {
  return lo + (hi - lo) * uniform();
}

double SimRng::sign() {
  return (gen_() >> 63) ? 1.0 : -1.0;
}

void SimRng::normal_pair(double* z0, double* z1) {
  const double u1 = 1.0 - uniform();  // (0, 1]: log stays finite
  const double u2 = uniform();
  const double rad = std::sqrt(-2.0 * std::log(u1));
  *z0 = rad * std::cos(2.0 * kPi * u2);
  *z1 = rad * std::sin(2.0 * kPi * u2);
}

// ---------------------------------------------------------------------------------------------
// Grids and board

std::vector<Orientation> paper_grid() {
  std::vector<Orientation> g;
  for (double a : {-30.0, -20.0, -10.0, 0.0, 10.0, 20.0, 30.0})
    for (double b : {-45.0, -30.0, -20.0, -10.0, 0.0, 10.0, 20.0, 30.0}) g.push_back({a, b});
  return g;
}

std::vector<Orientation> paper_holdout_grid() {
  std::vector<Orientation> g;
  for (double a : {-25.0, -15.0, 0.0, 15.0, 25.0})
    for (double b : {-25.0, -15.0, 15.0, 25.0}) g.push_back({a, b});
  return g;
}

std::map<int, Vec3> lattice_phantom(const Vec3& centre, int n, double pitch_mm) {
  std::map<int, Vec3> pts;
  const double h = 0.5 * (n - 1);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j)
      for (int k = 0; k < n; ++k)
        pts[n * n * i + n * j + k] = centre + pitch_mm * Vec3(i - h, j - h, k - h);
  return pts;
}

std::map<int, Vec3> paper_board() {
  std::map<int, Vec3> pts;
  constexpr int n = 27;
  constexpr double pitch = 10.0;
  for (int row = 0; row < n; ++row)
    for (int col = 0; col < n; ++col)
      pts[row * n + col] = Vec3((col - (n - 1) / 2) * pitch, (row - (n - 1) / 2) * pitch, 0.0);
  return pts;
}

// ---------------------------------------------------------------------------------------------
// The C-arm

double PrincipalPointSag::u0(double alpha_deg, double beta_deg) const {
  const double sa = std::sin(alpha_deg * kDegToRad), ca = std::cos(alpha_deg * kDegToRad);
  const double sb = std::sin(beta_deg * kDegToRad), cb = std::cos(beta_deg * kDegToRad);
  return cu + su[0] * sa * cb + su[1] * sb + su[2] * sa * sb + su[3] * (1.0 - ca * cb);
}

double PrincipalPointSag::v0(double alpha_deg, double beta_deg) const {
  const double sa = std::sin(alpha_deg * kDegToRad), ca = std::cos(alpha_deg * kDegToRad);
  const double sb = std::sin(beta_deg * kDegToRad), cb = std::cos(beta_deg * kDegToRad);
  return cv + sv[0] * sb + sv[1] * sa * cb + sv[2] * sa * sb + sv[3] * (1.0 - ca * cb);
}

Mat3 SimCarm::K(double alpha_deg, double beta_deg, double sid_mm) const {
  Mat3 K;
  K << f(sid_mm), 0, u0(alpha_deg, beta_deg), 0, f(sid_mm), v0(alpha_deg, beta_deg), 0, 0, 1;
  return K;
}

Mat4 SimCarm::T_w_cam(double alpha_deg, double beta_deg) const {
  // Follow a point from the imaging frame to the world through each physical motion.
  const Vec3 O(0.0, 0.0, kin.r);  // centre of the source circle, on the beta axis (ref x)
  const Vec3 a = kin.a.normalized();
  auto cam_to_world = [&](const Vec3& x_cam) {
    const Vec3 x_mot = kin.Eac * x_cam;
    const Vec3 x_beta = O + rotate(Vec3::UnitX(), beta_deg * kDegToRad, x_mot - O);
    const Vec3 x_ref = kin.p + rotate(a, alpha_deg * kDegToRad, x_beta - kin.p);
    return Vec3(kin.E0_R * x_ref + kin.E0_t);
  };
  Mat4 T = Mat4::Identity();
  const Vec3 origin = cam_to_world(Vec3::Zero());
  for (int i = 0; i < 3; ++i) T.block<3, 1>(0, i) = cam_to_world(Vec3::Unit(i)) - origin;
  T.block<3, 1>(0, 3) = origin;
  return T;
}

Mat34 SimCarm::P(double alpha_deg, double beta_deg, double sid_mm) const {
  const Camera c = camera(alpha_deg, beta_deg, sid_mm);
  const Mat3 R = c.T_w_cam.topLeftCorner<3, 3>().transpose();  // world -> camera
  Mat34 Rt;
  Rt.leftCols<3>() = R;
  Rt.col(3) = -R * c.T_w_cam.topRightCorner<3, 1>();
  return c.K * Rt;
}

Mat34 SimCarm::P_plate(double sid_mm) const {
  Mat34 Rt;
  Rt.leftCols<3>() = rot_z(plate.theta_deg);
  Rt.col(3) = Vec3(plate.t1_mm, plate.t2_mm, sid_mm + plate_eps_mm());
  if (!flex.enabled) return K(plate.alpha_deg, plate.beta_deg, sid_mm) * Rt;
  // The plate lies on the panel and moves with it; the flexed camera then looks at it.
  const Camera c = camera(plate.alpha_deg, plate.beta_deg, sid_mm);
  Mat4 T_plate = Mat4::Identity();
  T_plate.topRows<3>() = Rt;
  const Mat4 T = c.T_cam_flexed.inverse() * c.panel_motion * T_plate;
  return c.K * T.topRows<3>();
}

Vec3 SimCarm::gravity_mot(double alpha_deg, double beta_deg) const {
  // mot -> ref turns vectors by R_alpha R_beta; undo both, alpha first.
  const Vec3 g_beta = rotate(kin.a.normalized(), -alpha_deg * kDegToRad, gravity_ref(flex));
  return rotate(Vec3::UnitX(), -beta_deg * kDegToRad, g_beta);
}

Deflection SimCarm::deflection(double alpha_deg, double beta_deg) const {
  return deflect(flex, gravity_mot(alpha_deg, beta_deg));
}

SimCarm::Camera SimCarm::camera(double alpha_deg, double beta_deg, double sid_mm) const {
  Camera c;
  c.K = K(alpha_deg, beta_deg, sid_mm);
  c.T_w_cam = T_w_cam(alpha_deg, beta_deg);
  if (!flex.enabled) return c;
  // The deflection in the rigid imaging frame (x_mot = Eac x_cam).
  const Deflection d = deflection(alpha_deg, beta_deg);
  const Mat3 mot_to_cam = kin.Eac.transpose();
  const Vec3 source = mot_to_cam * d.source.shift_mm;
  const Vec3 shift = mot_to_cam * d.detector.shift_mm, tilt = mot_to_cam * d.detector.tilt_rad;
  const Mat3 R_tilt =
      tilt.norm() > 0.0 ? rotation(tilt, tilt.norm() / kDegToRad) : Mat3(Mat3::Identity());
  // The rigid panel: plane z = sid + delta, pixel (0, 0) at (-u0, -v0) pitches from the
  // central ray's foot D. It turns about D by the tilt and moves by the shift.
  const double pitch = pixel_pitch_mm, dist = sid_mm + delta_mm;
  const Vec3 D(0.0, 0.0, dist);
  c.panel_motion.topLeftCorner<3, 3>() = R_tilt;
  c.panel_motion.topRightCorner<3, 1>() = D + shift - R_tilt * D;
  const Vec3 pixel0 = R_tilt * (Vec3(-c.K(0, 2) * pitch, -c.K(1, 2) * pitch, dist) - D) + D + shift;
  const Vec3 normal = R_tilt.col(2);
  const double distance = normal.dot(pixel0 - source);  // source to panel plane
  const Vec3 foot = source + distance * normal;
  c.K << distance / pitch, 0, R_tilt.col(0).dot(foot - pixel0) / pitch,  //
      0, distance / pitch, R_tilt.col(1).dot(foot - pixel0) / pitch,     //
      0, 0, 1;
  // The flexed imaging frame: origin at the moved source, axes along the panel's.
  c.T_cam_flexed.topLeftCorner<3, 3>() = R_tilt;
  c.T_cam_flexed.topRightCorner<3, 1>() = source;
  c.T_w_cam = c.T_w_cam * c.T_cam_flexed;
  return c;
}

SimCarm default_carm(bool roll90) {
  SimCarm c;
  c.name = "default";
  c.roll90 = roll90;
  c.kin.r = 760.0;
  c.kin.a = alpha_axis(1.2, 30.0, +1.0);
  c.kin.p = Vec3(3.0, 0.0, 760.0 - 4.0);  // misses the beta axis by 4 mm
  // Board 35 mm nearer the source than the isocentre (275 mm before the detector at
  // SID 1000), 14 mm off the central ray, tilted 2 deg, turned 5 deg.
  place_board(&c.kin, Vec3(12.0, -8.0, 760.0 - 35.0), 2.0, 60.0, 5.0);
  c.kin.Eac = rotation(Vec3(0.6, -0.8, 0.0), 0.6) * rot_z(roll90 ? 90.3 : 0.3);
  c.pixel_pitch_mm = 0.4;
  c.delta_mm = 4.5;
  c.sag.cu = 511.5 + 6.2;
  c.sag.cv = 511.5 - 4.8;
  const double su[4] = {5.0, 1.2, -0.8, 2.0}, sv[4] = {-4.0, 1.5, 0.7, -2.5};
  for (int i = 0; i < 4; ++i) c.sag.su[i] = su[i], c.sag.sv[i] = sv[i];
  c.plate.gap_mm = 9.0;
  c.plate.theta_deg = 17.0;
  c.plate.t1_mm = 4.0;
  c.plate.t2_mm = -6.0;
  return c;
}

SimCarm default_flex_carm(double flex_scale, bool roll90) {
  SimCarm c = default_carm(roll90);
  c.flex = default_gravity_flex(flex_scale);
  return c;
}

SimCarm random_carm(std::uint64_t seed, const RandomCarmOptions& opt) {
  SimRng rng(seed);
  SimCarm c;
  c.name = "random";
  c.seed = seed;
  c.randomised = true;
  c.roll90 = opt.roll90;
  c.kin.r = rng.uniform(700.0, 800.0);
  c.kin.a =
      alpha_axis(rng.uniform(0.5, 2.0), rng.uniform(0.0, 360.0), opt.flip_alpha_sense ? -1.0 : 1.0);
  c.kin.p =
      Vec3(rng.sign() * rng.uniform(1.0, 6.0), 0.0, c.kin.r + rng.sign() * rng.uniform(1.0, 6.0));
  // Board 20-50 mm nearer the source than the isocentre and up to 20 mm off the axis.
  const Vec3 board(rng.uniform(-20.0, 20.0), rng.uniform(-20.0, 20.0),
                   c.kin.r - rng.uniform(20.0, 50.0));
  const double tilt = rng.uniform(0.5, 3.0), tilt_dir = rng.uniform(0.0, 360.0);
  place_board(&c.kin, board, tilt, tilt_dir, rng.uniform(-10.0, 10.0));
  const double ac_dir = rng.uniform(0.0, 360.0);
  const Vec3 ac_axis(std::cos(ac_dir * kDegToRad), std::sin(ac_dir * kDegToRad), 0.0);
  const double ac_tilt = rng.uniform(0.2, 1.0), ac_roll = rng.uniform(-1.0, 1.0);
  c.kin.Eac = rotation(ac_axis, ac_tilt) * rot_z((opt.roll90 ? 90.0 : 0.0) + ac_roll);
  c.pixel_pitch_mm = 0.4;
  c.delta_mm = rng.sign() * rng.uniform(2.0, 8.0);
  c.sag.cu = 511.5 + rng.uniform(-15.0, 15.0);
  c.sag.cv = 511.5 + rng.uniform(-15.0, 15.0);
  const double main_lo = 3.0, main_hi = 8.0;
  c.sag.su[0] = rng.sign() * rng.uniform(main_lo, main_hi);
  c.sag.su[1] = rng.uniform(-2.0, 2.0);
  c.sag.su[2] = rng.uniform(-1.5, 1.5);
  c.sag.su[3] = rng.uniform(-3.0, 3.0);
  c.sag.sv[0] = rng.sign() * rng.uniform(main_lo, main_hi);
  c.sag.sv[1] = rng.uniform(-2.0, 2.0);
  c.sag.sv[2] = rng.uniform(-1.5, 1.5);
  c.sag.sv[3] = rng.uniform(-3.0, 3.0);
  c.plate.gap_mm = rng.uniform(5.0, 30.0);
  c.plate.theta_deg = rng.uniform(-180.0, 180.0);
  c.plate.t1_mm = rng.uniform(-10.0, 10.0);
  c.plate.t2_mm = rng.uniform(-10.0, 10.0);
  return c;
}

// ---------------------------------------------------------------------------------------------
// Simulation

void SimOptions::validate() const {
  auto bad = [](const std::string& what) {
    throw std::invalid_argument("simulator option " + what);
  };
  if (!(noise_px >= 0.0) || !std::isfinite(noise_px)) bad("noise_px must be finite and >= 0");
  if (!(drop_fraction >= 0.0 && drop_fraction <= 1.0)) bad("drop_fraction must be in [0, 1]");
  if (!(outlier_fraction >= 0.0 && outlier_fraction <= 1.0))
    bad("outlier_fraction must be in [0, 1]");
  if (!(outlier_min_px >= 0.0 && outlier_min_px <= outlier_max_px) ||
      !std::isfinite(outlier_max_px))
    bad("outlier_min_px / outlier_max_px must satisfy 0 <= min <= max < inf");
  if (sids.empty() && !plate_series)
    bad("sids is empty and plate_series is off: nothing to simulate");
  for (double s : sids)
    if (!(s > 0.0) || !std::isfinite(s)) bad("sids must be positive, finite mm");
  if (!sids.empty() && orientations.empty()) bad("orientations is empty");
  for (const Orientation& o : orientations)
    if (!std::isfinite(o.alpha_deg) || !std::isfinite(o.beta_deg))
      bad("orientations must be finite");
  if (plate_series) {
    if (plate_sids.size() < 3)
      bad("plate_sids needs at least 3 SIDs (MODEL.md (31) has 3 unknowns)");
    for (double s : plate_sids)
      if (!(s > 0.0) || !std::isfinite(s)) bad("plate_sids must be positive, finite mm");
  }
  if (min_view_points < 6) bad("min_view_points must be >= 6 (the dataset format's minimum)");
  if (phantom.empty()) bad("phantom is empty");
}

Dataset simulate(const SimCarm& carm, const SimOptions& opt, SimTruth* truth) {
  opt.validate();
  Dataset d;
  d.width = carm.width;
  d.height = carm.height;
  d.pixel_spacing_mm = carm.pixel_pitch_mm;
  d.phantom = opt.phantom;
  d.phantom_name = opt.phantom_name;
  d.device =
      "carm-sim " + carm.name + (carm.randomised ? " seed " + std::to_string(carm.seed) : "");
  if (carm.flex.enabled) {
    carm.flex.validate();
    char scale[48];
    std::snprintf(scale, sizeof scale, " gravity flex x%.6g", carm.flex.scale);
    d.device += scale;
  }
  SimTruth t;
  t.carm = carm;
  t.options = opt;
  SimRng rng(opt.seed);

  auto add_view = [&](double alpha, double beta, double sid, Setup setup, const Mat34& P) {
    SimViewTruth vt;
    vt.alpha_deg = alpha;
    vt.beta_deg = beta;
    vt.sid_mm = sid;
    vt.setup = setup;
    vt.P = P;
    // The plate series stands at the plate's orientation (its alpha, beta are the same).
    const Mat3 K = carm.camera(alpha, beta, sid).K;
    vt.f = K(0, 0);
    vt.u0 = K(0, 2);
    vt.v0 = K(1, 2);
    if (carm.flex.enabled) {
      vt.flexed = true;
      vt.deflection = carm.deflection(alpha, beta);
    }
    DatasetView view;
    view.alpha_deg = alpha;
    view.beta_deg = beta;
    view.sid_mm = sid;
    view.setup = setup;
    const double umax = carm.width - 0.5, vmax = carm.height - 0.5;
    for (const auto& [id, X] : opt.phantom) {
      // Every point draws the same six numbers whatever happens to it, so that changing one
      // option (or the geometry) does not reshuffle the perturbations of the others.
      const double r_drop = rng.uniform();
      double z0, z1;
      rng.normal_pair(&z0, &z1);
      const double r_out = rng.uniform(), r_mag = rng.uniform(), r_dir = rng.uniform();

      const Vec3 h = P.leftCols<3>() * X + P.col(3);
      if (!(h.z() > 0.0)) {
        ++vt.n_behind;
        continue;
      }
      if (r_drop < opt.drop_fraction) {
        ++vt.n_dropped;
        continue;
      }
      double u = h.x() / h.z() + opt.noise_px * z0;
      double v = h.y() / h.z() + opt.noise_px * z1;
      bool outlier = false;
      if (r_out < opt.outlier_fraction) {
        const double mag = opt.outlier_min_px + (opt.outlier_max_px - opt.outlier_min_px) * r_mag;
        u += mag * std::cos(2.0 * kPi * r_dir);
        v += mag * std::sin(2.0 * kPi * r_dir);
        outlier = true;
      }
      if (!(u >= -0.5 && u <= umax && v >= -0.5 && v <= vmax)) {
        ++vt.n_outside;
        continue;
      }
      if (outlier) vt.outlier_ids.push_back(id);
      view.points.push_back({id, u, v});
    }
    if (view.points.size() < opt.min_view_points) {
      d.warnings.push_back("simulate: view alpha " + std::to_string(alpha) + " beta " +
                           std::to_string(beta) + " sid " + std::to_string(sid) + " kept only " +
                           std::to_string(view.points.size()) + " points; omitted");
      t.omitted.push_back(vt);
      return;
    }
    d.views.push_back(std::move(view));
    t.views.push_back(std::move(vt));
  };

  for (double sid : opt.sids)
    for (const Orientation& o : opt.orientations)
      add_view(o.alpha_deg, o.beta_deg, sid, Setup::Motion, carm.P(o.alpha_deg, o.beta_deg, sid));
  if (opt.plate_series)
    for (double sid : opt.plate_sids)
      add_view(carm.plate.alpha_deg, carm.plate.beta_deg, sid, Setup::PlateOnDetector,
               carm.P_plate(sid));
  if (truth) *truth = std::move(t);
  return d;
}

// ---------------------------------------------------------------------------------------------
// Truth file

namespace {

// The truth must be exact: every number goes in as raw %.17g text (util/json_write.hpp).
using json::add_exact;
using json::exact_array;
using json::exact_number;

template <typename M>
cJSON* mat_json(const M& m) {
  cJSON* a = cJSON_CreateArray();
  for (int i = 0; i < m.rows(); ++i) {
    cJSON* row = cJSON_CreateArray();
    for (int j = 0; j < m.cols(); ++j) cJSON_AddItemToArray(row, exact_number(m(i, j)));
    cJSON_AddItemToArray(a, row);
  }
  return a;
}

cJSON* vec3_json(const Vec3& v) {
  return exact_array(v.data(), 3);
}

// A simulated view as the truth file records it: the format's fields, then what only the
// simulator knows (the bent gantry's state, the outliers, the points lost).
TruthFileView file_view(const SimViewTruth& v) {
  TruthFileView fv;
  fv.view.alpha_deg = v.alpha_deg;
  fv.view.beta_deg = v.beta_deg;
  fv.view.sid_mm = v.sid_mm;
  fv.view.plate_on_detector = v.setup == Setup::PlateOnDetector;
  fv.view.P = v.P;
  fv.view.f_px = v.f;
  fv.view.u0_px = v.u0;
  fv.view.v0_px = v.v0;
  fv.members = [&v](cJSON* o) {
    if (v.flexed) {  // provenance: the state of the bent gantry at this view, in `mot`
      cJSON* fl = cJSON_AddObjectToObject(o, "flex");
      const Deflection& d = v.deflection;
      cJSON_AddItemToObject(fl, "gravity_mot", vec3_json(d.gravity_mot));
      cJSON_AddItemToObject(fl, "source_shift_mm", vec3_json(d.source.shift_mm));
      cJSON_AddItemToObject(fl, "detector_shift_mm", vec3_json(d.detector.shift_mm));
      cJSON_AddItemToObject(fl, "detector_tilt_rad", vec3_json(d.detector.tilt_rad));
    }
    cJSON* ids = cJSON_CreateArray();
    for (int id : v.outlier_ids) cJSON_AddItemToArray(ids, exact_number(id));
    cJSON_AddItemToObject(o, "outlier_ids", ids);
    add_exact(o, "n_behind", v.n_behind);
    add_exact(o, "n_outside", v.n_outside);
    add_exact(o, "n_dropped", v.n_dropped);
  };
  return fv;
}

TruthViewSet file_views(const SimTruth& t) {
  TruthViewSet set;
  for (const SimViewTruth& v : t.views) set.views.push_back(file_view(v));
  for (const SimViewTruth& v : t.omitted) set.omitted.push_back(file_view(v));
  return set;
}

// The gravity flex's parameters (written only when it is on: rigid truth files are unchanged).
void add_flex(cJSON* carm, const GravityFlex& f) {
  cJSON* o = cJSON_AddObjectToObject(carm, "flex");
  cJSON_AddStringToObject(o, "model",
                          "gravity flex (docs/simulator.md): quarter-circle cantilever arcs at "
                          "both ends of the C plus the detector's SID slide; T_w_cam = rigid "
                          "chain * [R(detector tilt) | source shift]; square-pixel K");
  add_exact(o, "scale", f.scale);
  cJSON_AddItemToObject(o, "gravity_ref", vec3_json(gravity_ref(f)));
  add_exact(o, "gravity_tilt_deg", f.gravity_tilt_deg);
  add_exact(o, "gravity_tilt_dir_deg", f.gravity_tilt_dir_deg);
  add_exact(o, "arc_radius_mm", f.arc_radius_mm);
  add_exact(o, "source_in_plane_mm", f.source_in_plane_mm);
  add_exact(o, "source_out_of_plane_mm", f.source_out_of_plane_mm);
  add_exact(o, "detector_in_plane_mm", f.detector_in_plane_mm);
  add_exact(o, "detector_out_of_plane_mm", f.detector_out_of_plane_mm);
  add_exact(o, "torsion_ratio", f.torsion_ratio);
  add_exact(o, "slide_mm", f.slide_mm);
  add_exact(o, "slide_play_mm", f.slide_play_mm);
  add_exact(o, "slide_play_width_g", f.slide_play_width_g);
}

// The file's head: the C-arm and the options that made it.
void add_head(cJSON* r, const SimTruth& truth) {
  const SimCarm& c = truth.carm;
  const SimOptions& op = truth.options;
  cJSON* carm = cJSON_AddObjectToObject(r, "carm");
  cJSON_AddStringToObject(carm, "name", c.name.c_str());
  json::add_uint64(carm, "seed", c.seed);
  cJSON_AddBoolToObject(carm, "randomised", c.randomised);
  cJSON_AddBoolToObject(carm, "roll90", c.roll90);
  add_exact(carm, "width", c.width);
  add_exact(carm, "height", c.height);
  add_exact(carm, "pixel_pitch_mm", c.pixel_pitch_mm);
  add_exact(carm, "k_px_per_mm", c.k_px_per_mm());
  add_exact(carm, "delta_mm", c.delta_mm);
  cJSON_AddStringToObject(carm, "chain", "T_w_cam = E0 * Ealpha(a, p) * Ebeta(r) * Eac (MODEL.md)");
  cJSON_AddItemToObject(carm, "E0_R", mat_json(c.kin.E0_R));
  cJSON_AddItemToObject(carm, "E0_t_mm", vec3_json(c.kin.E0_t));
  add_exact(carm, "r_mm", c.kin.r);
  cJSON_AddItemToObject(carm, "a", vec3_json(c.kin.a));
  cJSON_AddItemToObject(carm, "p_mm", vec3_json(c.kin.p));
  cJSON_AddItemToObject(carm, "Eac", mat_json(c.kin.Eac));
  cJSON* pp = cJSON_AddObjectToObject(carm, "principal_point");
  cJSON_AddStringToObject(
      pp, "model",
      "u0 = cu + su0 sin a cos b + su1 sin b + su2 sin a sin b + su3 (1 - cos a cos b); "
      "v0 = cv + sv0 sin b + sv1 sin a cos b + sv2 sin a sin b + sv3 (1 - cos a cos b)");
  add_exact(pp, "cu", c.sag.cu);
  add_exact(pp, "cv", c.sag.cv);
  cJSON_AddItemToObject(pp, "su", exact_array(c.sag.su, 4));
  cJSON_AddItemToObject(pp, "sv", exact_array(c.sag.sv, 4));
  if (c.flex.enabled) add_flex(carm, c.flex);
  cJSON* pl = cJSON_AddObjectToObject(carm, "plate");
  add_exact(pl, "gap_mm", c.plate.gap_mm);
  add_exact(pl, "eps_mm", c.plate_eps_mm());
  add_exact(pl, "theta_deg", c.plate.theta_deg);
  add_exact(pl, "t1_mm", c.plate.t1_mm);
  add_exact(pl, "t2_mm", c.plate.t2_mm);
  add_exact(pl, "alpha_deg", c.plate.alpha_deg);
  add_exact(pl, "beta_deg", c.plate.beta_deg);

  cJSON* o = cJSON_AddObjectToObject(r, "options");
  json::add_uint64(o, "seed", op.seed);
  cJSON_AddItemToObject(o, "sids_mm",
                        exact_array(op.sids.data(), static_cast<int>(op.sids.size())));
  add_exact(o, "n_orientations", static_cast<double>(op.orientations.size()));
  add_exact(o, "noise_px", op.noise_px);
  add_exact(o, "drop_fraction", op.drop_fraction);
  add_exact(o, "outlier_fraction", op.outlier_fraction);
  add_exact(o, "outlier_min_px", op.outlier_min_px);
  add_exact(o, "outlier_max_px", op.outlier_max_px);
  cJSON_AddBoolToObject(o, "plate_series", op.plate_series);
  cJSON_AddItemToObject(o, "plate_sids_mm",
                        exact_array(op.plate_sids.data(), static_cast<int>(op.plate_sids.size())));
  add_exact(o, "min_view_points", static_cast<double>(op.min_view_points));
}

}  // namespace

std::string truth_to_json(const SimTruth& truth, const SimTruth* holdout,
                          const std::vector<std::string>& closing_members) {
  TruthFile file;  // the format is fitter/truth's (truth_write.hpp)
  file.head = [&truth](cJSON* r) { add_head(r, truth); };
  file.views = file_views(truth);
  if (holdout) {
    file.holdout = file_views(*holdout);
    file.holdout->members = [holdout](cJSON* h) {
      json::add_uint64(h, "seed", holdout->options.seed);
    };
  }
  file.tail = closing_members;
  return truth_file_json(file);
}


}  // namespace carm::fit
