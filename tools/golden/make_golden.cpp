// carm-make-golden: the golden vectors of blob format 1.0.
//
// A handful of models with fixed, deliberately non-ideal parameters (tilted and skewed
// alpha axis, off-axis p, E0 far from identity, tilted Eac, one detector rolled 90 deg),
// written through the blob writer, read back, and evaluated with reference_eval at queries
// that cover the domain, its edges, the calibrated views, points just outside, other SIDs
// and non-finite inputs. Output is deterministic: same inputs, same bytes.
//
//   carm-make-golden --out-dir DIR
// writes DIR/tests/golden/v1.0/<name>.carm (+ .json twin) and
// DIR/tests/runtime/golden/golden_v1.c. Pass the source tree as DIR to update the
// committed files.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <limits>
#include <string>
#include <vector>

#include "blob/blob.hpp"
#include "geometry/geometry.hpp"
#include "model/model.hpp"
#include "util/file_io.hpp"
#include "util/sha256.hpp"

using namespace carm::fit;

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

// (deg * kPi) / 180, not deg * kDegToRad: the golden files were written with this rounding.
Mat3 rot(double x, double y, double z, double deg) {
  return Eigen::AngleAxisd(deg * kPi / 180.0, Vec3(x, y, z).normalized()).toRotationMatrix();
}
// Small tilts about x, y, z (degrees), applied after `base`.
Mat3 tilted(const Mat3& base, double rx, double ry, double rz) {
  return base * rot(1, 0, 0, rx) * rot(0, 1, 0, ry) * rot(0, 0, 1, rz);
}

Metadata meta_for(const std::string& name, std::uint32_t n_points) {
  Metadata md;
  md.created_unix_s = 1797206400;  // 2026-12-14 00:00 UTC, fixed for reproducibility
  const std::string pretend_dataset = "carm golden dataset " + name;
  md.dataset_sha256 = sha256(pretend_dataset.data(), pretend_dataset.size());
  md.rms_px = 0.3125;
  md.mean_px = 0.265625;
  md.max_px = 1.4375;
  md.n_points = n_points;
  md.n_rejected = 3;
  md.seed = 20081010;
  md.device = "golden C-arm \xc2\xb5-test (synthetic)";  // one non-ASCII character
  md.phantom = "li2008-board-27x27";
  md.fitter_version = "carm golden 1.0";
  return md;
}

// The chain of a plausible C-arm whose isocentre sits near the world origin.
Kinematics chain(double r, const Vec3& a, const Vec3& p, const Mat3& E0_R, const Vec3& iso_offset,
                 const Mat3& Eac) {
  Kinematics k;
  k.E0_R = E0_R;
  k.r = r;
  k.E0_t = -(E0_R * Vec3(0, 0, r)) + iso_offset;  // ref (0,0,r) lands near the world origin
  k.a = a.normalized();
  k.p = p;
  k.Eac = Eac;
  return k;
}

Model make_m1() {
  Model m;
  m.kind = ModelKind::M1;
  m.image_width = 1024;
  m.image_height = 1024;
  m.pixel_pitch_mm = 0.3;
  m.kin = chain(782.5, Vec3(0.021, 0.998, -0.034), Vec3(4.2, 0.0, 778.9), rot(0.3, -0.8, 0.5, 37.0),
                Vec3(3.1, -2.7, 5.3), tilted(Mat3::Identity(), 0.8, -0.5, 1.2));
  m.focal_kind = FocalKind::Fixed;
  m.f_px = 3310.4;
  m.sid_cal_mm = 1000.0;
  const double views[12][2] = {{0, 0},   {0, -20}, {0, 20},    {-30, 0}, {30, 0},  {-30, -20},
                               {30, 20}, {15, 10}, {-15, -10}, {45, 0},  {-45, 5}, {20, -25}};
  Domain& d = m.domain;
  d.alpha_min_deg = -45;
  d.alpha_max_deg = 45;
  d.beta_min_deg = -25;
  d.beta_max_deg = 20;
  d.sid_min_mm = 1000;
  d.sid_max_mm = 1000;
  d.angle_tol_deg = 0.5;
  d.sid_tol_mm = 1.0;
  for (int i = 0; i < 12; ++i) {
    d.views.push_back({views[i][0], views[i][1], 1000.0});
    m.view_pp.emplace_back(508.25 + 0.75 * i - 0.125 * i * i, 515.5 - 1.25 * i + 0.0625 * i * i);
  }
  m.meta = meta_for("m1_12views", 12 * 729 - 3);
  return m;
}

Model make_m2() {
  Model m;
  m.kind = ModelKind::M2;
  m.flags = 1;  // dewarped
  m.image_width = 1240;
  m.image_height = 1000;
  m.pixel_pitch_mm = 0.25;
  // The detector is mounted rolled by 90 degrees: Eac is far from identity.
  m.kin = chain(765.25, Vec3(-0.035, 0.9975, 0.052), Vec3(-6.8, 0.0, 770.4),
                rot(-0.6, 0.2, 0.77, 112.0), Vec3(-4.4, 1.9, -8.2),
                tilted(rot(0, 0, 1, 90.0), -0.6, 0.9, 0.35));
  m.focal_kind = FocalKind::Fixed;
  m.f_px = 4405.75;
  m.sid_cal_mm = 1100.0;
  AnglePoly u, v;
  u.degree = v.degree = 2;
  u.alpha_c = v.alpha_c = 5.0;
  u.alpha_s = v.alpha_s = 45.0;
  u.beta_c = v.beta_c = -2.5;
  u.beta_s = v.beta_s = 30.0;
  u.coef = {621.3, 6.1, -3.4, 1.2, -0.8, 0.5};
  v.coef = {497.7, -2.2, 7.9, 0.6, 1.1, -0.9};
  m.u0_poly = u;
  m.v0_poly = v;
  Domain& d = m.domain;
  d.alpha_min_deg = -60;
  d.alpha_max_deg = 60;
  d.beta_min_deg = -30;
  d.beta_max_deg = 30;
  d.sid_min_mm = 1100;
  d.sid_max_mm = 1100;
  d.angle_tol_deg = 0.25;
  d.sid_tol_mm = 0.5;
  for (double a : {-60.0, -30.0, 0.0, 30.0, 60.0})
    for (double b : {-30.0, 0.0, 30.0}) d.views.push_back({a, b, 1100.0});
  m.meta = meta_for("m2_deg2", 15 * 729);
  return m;
}

Model make_m3() {
  Model m;
  m.kind = ModelKind::M3;
  m.image_width = 1024;
  m.image_height = 1024;
  m.pixel_pitch_mm = 0.308;
  m.kin =
      chain(791.75, Vec3(0.044, 0.995, 0.027), Vec3(9.6, 0.0, 801.2), rot(0.9, 0.3, -0.4, 163.0),
            Vec3(6.2, 4.1, -3.3), tilted(Mat3::Identity(), -1.1, 0.7, -2.3));
  m.focal_kind = FocalKind::LinearSid;
  m.k_px_per_mm = 3.2478;
  m.delta_mm = 12.7;
  AnglePoly u, v;
  u.degree = v.degree = 4;
  u.alpha_c = v.alpha_c = 7.5;
  u.alpha_s = v.alpha_s = 67.5;
  u.beta_c = v.beta_c = 0.0;
  u.beta_s = v.beta_s = 40.0;
  u.coef = {509.8, 4.6,   -2.9, 1.7,   -0.6, 0.9,  -0.45, 0.3,
            0.2,   -0.15, 0.12, -0.08, 0.05, 0.07, -0.03};
  v.coef = {514.1, -1.3, 5.2,   -0.7, 1.4,   -0.35, 0.25, -0.4,
            0.18,  0.1,  -0.06, 0.09, -0.11, 0.04,  0.02};
  m.u0_poly = u;
  m.v0_poly = v;
  Domain& d = m.domain;
  d.alpha_min_deg = -60;
  d.alpha_max_deg = 75;
  d.beta_min_deg = -40;
  d.beta_max_deg = 40;
  d.sid_min_mm = 900;
  d.sid_max_mm = 1200;
  d.angle_tol_deg = 0.5;
  d.sid_tol_mm = 1.0;
  for (double a : {-60.0, -30.0, 0.0, 30.0, 60.0, 75.0})
    for (double b : {-40.0, 0.0, 40.0}) d.views.push_back({a, b, a == 0.0 ? 1200.0 : 1050.0});
  for (double s : {900.0, 975.0, 1125.0}) d.views.push_back({0.0, 0.0, s});
  m.meta = meta_for("m3_deg4", 21 * 729 - 3);
  return m;
}

Model make_dumay() {
  Model m;
  m.kind = ModelKind::Dumay;
  m.image_width = 960;
  m.image_height = 960;
  m.pixel_pitch_mm = 0.32;
  // The ideal model: axes orthogonal and intersecting at the isocentre, Eac = I.
  m.kin = chain(760.0, Vec3(0, 1, 0), Vec3(0, 0, 760.0), rot(-0.2, 0.95, 0.1, 71.0), Vec3(0, 0, 0),
                Mat3::Identity());
  m.focal_kind = FocalKind::LinearSid;
  m.k_px_per_mm = 3.125;
  m.delta_mm = -4.5;
  AnglePoly u, v;
  u.coef = {479.5};
  v.coef = {479.5};
  m.u0_poly = u;
  m.v0_poly = v;
  Domain& d = m.domain;
  d.alpha_min_deg = -90;
  d.alpha_max_deg = 90;
  d.beta_min_deg = -45;
  d.beta_max_deg = 45;
  d.sid_min_mm = 950;
  d.sid_max_mm = 1150;
  d.angle_tol_deg = 1.0;
  d.sid_tol_mm = 2.0;
  for (double a : {-90.0, 0.0, 90.0}) d.views.push_back({a, 0.0, 1000.0});
  d.views.push_back({0.0, 45.0, 1150.0});
  m.meta = meta_for("dumay", 4 * 729);
  return m;
}

Model make_per_view() {
  Model m;
  m.kind = ModelKind::PerView;
  m.image_width = 1024;
  m.image_height = 768;
  m.pixel_pitch_mm = 0.3;
  const Kinematics k =
      chain(778.0, Vec3(0.02, 0.999, -0.01), Vec3(2.0, 0, 775.0), rot(0.1, 0.9, -0.3, 24.0),
            Vec3(1.0, 2.0, -1.5), tilted(Mat3::Identity(), 0.4, -0.3, 0.6));
  const double views[5][3] = {
      {0, 0, 1000}, {30, 0, 1000}, {-30, 10, 1000}, {0, 0, 1150}, {45, -20, 1150}};
  Domain& d = m.domain;
  d.alpha_min_deg = -30;
  d.alpha_max_deg = 45;
  d.beta_min_deg = -20;
  d.beta_max_deg = 10;
  d.sid_min_mm = 1000;
  d.sid_max_mm = 1150;
  d.angle_tol_deg = 0.5;
  d.sid_tol_mm = 2.0;
  for (int i = 0; i < 5; ++i) {
    d.views.push_back({views[i][0], views[i][1], views[i][2]});
    const Mat4 T = T_w_cam(k, views[i][0], views[i][1]);
    PerViewCamera c;
    // Each view's own small deviation from the chain, as a static calibration finds.
    c.R = rot(1, 2, 3, 0.15 * (i + 1)) * T.topLeftCorner<3, 3>().transpose();
    c.t = -c.R * T.topRightCorner<3, 1>() + Vec3(0.5 * i, -0.25 * i, 1.5 - i);
    c.f = views[i][2] / m.pixel_pitch_mm + 7.25 * (i - 2);
    c.u0 = 509.5 + 2.5 * i;
    c.v0 = 386.0 - 1.75 * i;
    m.view_cams.push_back(c);
  }
  m.meta = meta_for("per_view", 5 * 729);
  return m;
}

// Flex (blob 1.1): the M3 chain with flex terms of realistic size (rotations ~1e-3 rad,
// translations 1-3 mm, focal ~1e-2, aspect ~3e-3, skew ~2 px), a POLY basis of order 2
// whose channels use 1 to 6 terms (focal and skew fewer, one channel absent) and the
// LINEAR_SID focal law.
Model make_flex_poly() {
  Model m = make_m3();
  m.kind = ModelKind::Flex;
  m.u0_poly.degree = m.v0_poly.degree = 2;
  m.u0_poly.coef.resize(6);
  m.v0_poly.coef.resize(6);
  FlexBasis& b = m.flex.basis;
  b.kind = FlexBasisKind::Poly;
  b.order = 2;
  b.alpha_c = 7.5;
  b.alpha_s = 67.5;
  b.beta_c = 0.0;
  b.beta_s = 40.0;
  m.flex.coef[kFlexRotX] = {1.2e-3, -0.4e-3, 0.7e-3, 0.2e-3, -0.15e-3, 0.1e-3};
  m.flex.coef[kFlexRotY] = {-0.8e-3, 0.9e-3, -0.3e-3, 0.25e-3, 0.05e-3, -0.2e-3};
  m.flex.coef[kFlexRotZ] = {0.5e-3, 0.2e-3, -0.6e-3};
  m.flex.coef[kFlexTX] = {1.8, -0.9, 0.6, 0.3, -0.2, 0.15};
  m.flex.coef[kFlexTY] = {-2.4, 1.1, -1.3, 0.4, 0.35, -0.25};
  m.flex.coef[kFlexTZ] = {2.9, 0.7, 0.8};
  m.flex.coef[kFlexFocal] = {1.1e-2, -3e-3, 2e-3};
  m.flex.coef[kFlexAspect] = {3e-3};
  // kFlexSkew: 2 px at the centre, varying with alpha
  m.flex.coef[kFlexSkew] = {2.0, -0.75};
  m.meta = meta_for("flex_poly", 21 * 729 - 3);
  m.meta.fitter_version = "carm golden 1.1";
  return m;
}

// Flex with the GRAVITY basis of order 2 (all 9 terms for the rotations) and a FIXED focal
// length: the M2 chain at one SID, gravity along -y of ref (the world's vertical), the
// basis axis the chain's alpha axis.
Model make_flex_gravity() {
  Model m = make_m2();
  m.kind = ModelKind::Flex;
  m.flags = 0;
  FlexBasis& b = m.flex.basis;
  b.kind = FlexBasisKind::Gravity;
  b.order = 2;
  b.gravity_ref = Vec3(0.012, -0.9995, 0.028).normalized();
  b.gravity_axis = m.kin.a;
  m.flex.coef[kFlexRotX] = {0.3e-3, 1.1e-3, -0.4e-3, 0.6e-3, -0.2e-3, 0.3e-3, 0.1e-3, -0.15e-3, 0.05e-3};
  m.flex.coef[kFlexRotY] = {-0.2e-3, 0.5e-3, 0.9e-3, -0.7e-3, 0.1e-3, -0.25e-3, 0.2e-3, 0.05e-3, -0.1e-3};
  m.flex.coef[kFlexRotZ] = {0.1e-3, -0.3e-3, 0.4e-3, 0.2e-3};
  m.flex.coef[kFlexTX] = {0.4, 2.1, -0.6, 0.9};
  m.flex.coef[kFlexTY] = {-0.7, 0.5, 2.6, -1.2, 0.3, -0.4, 0.2, 0.1, -0.3};
  m.flex.coef[kFlexTZ] = {1.1, -0.4, 0.8, 1.9};
  m.flex.coef[kFlexFocal] = {-0.8e-2, 0.4e-2, 0.9e-2, -0.5e-2};
  m.flex.coef[kFlexAspect] = {2.5e-3, 0.6e-3};
  m.flex.coef[kFlexSkew] = {};  // absent: K[0][1] = 0
  m.meta = meta_for("flex_gravity", 15 * 729);
  m.meta.fitter_version = "carm golden 1.1";
  return m;
}

// Read-outs mirrored (blob 1.2, MODL bits 1, 2): the M3 chain read out mirrored in u, and
// the POLY flex model (skew, LINEAR_SID) mirrored in v and dewarped; their poses are those
// of the models they copy times the image flip (section 5.10).
Model make_m3_mirrored_u() {
  Model m = make_m3();
  m.flags = kModelMirroredU;
  m.meta = meta_for("m3_mirrored_u", 21 * 729 - 3);
  m.meta.fitter_version = "carm golden 1.2";
  return m;
}

Model make_flex_poly_mirrored_v() {
  Model m = make_flex_poly();
  m.flags = kModelDewarped | kModelMirroredV;
  m.meta = meta_for("flex_poly_mirrored_v", 21 * 729 - 3);
  m.meta.fitter_version = "carm golden 1.2";
  return m;
}

struct Query {
  double alpha, beta, sid;
};

std::vector<double> linspace(double lo, double hi, int n) {
  std::vector<double> v;
  for (int i = 0; i < n; ++i) v.push_back(n == 1 ? lo : lo + (hi - lo) * i / (n - 1));
  return v;
}

std::vector<Query> queries_for(const Model& m) {
  const Domain& d = m.domain;
  std::vector<Query> q;
  const bool fixed = m.kind != ModelKind::PerView && m.focal_kind == FocalKind::Fixed;
  const double sid0 = fixed ? m.sid_cal_mm : d.views[0].sid_mm;
  // The domain on a grid, edges and corners included.
  std::vector<double> sids = {sid0};
  if (m.kind != ModelKind::PerView && m.focal_kind == FocalKind::LinearSid)
    sids = linspace(d.sid_min_mm, d.sid_max_mm, 3);
  if (m.kind == ModelKind::PerView) sids = {1000.0, 1150.0};
  const int na = sids.size() > 1 ? 7 : 9, nb = sids.size() > 1 ? 5 : 7;
  for (double s : sids)
    for (double a : linspace(d.alpha_min_deg, d.alpha_max_deg, na))
      for (double b : linspace(d.beta_min_deg, d.beta_max_deg, nb)) q.push_back({a, b, s});
  // Every calibrated view exactly, then just inside and just outside its angle tolerance.
  for (const ViewKey& v : d.views) q.push_back({v.alpha_deg, v.beta_deg, v.sid_mm});
  const ViewKey& v0 = d.views[0];
  const double t = d.angle_tol_deg;
  q.push_back({v0.alpha_deg + 0.6 * t, v0.beta_deg + 0.6 * t, v0.sid_mm});
  q.push_back({v0.alpha_deg + 0.8 * t, v0.beta_deg + 0.8 * t, v0.sid_mm});
  q.push_back({v0.alpha_deg + t, v0.beta_deg, v0.sid_mm});  // exactly at the tolerance
  // Halfway between views 0 and 1: a tie, the lower index wins.
  const ViewKey& v1 = d.views[1];
  q.push_back({0.5 * (v0.alpha_deg + v1.alpha_deg), 0.5 * (v0.beta_deg + v1.beta_deg), v0.sid_mm});
  // Just outside each range, by 0.01 and by one ulp.
  const double mid_a = 0.5 * (d.alpha_min_deg + d.alpha_max_deg),
               mid_b = 0.5 * (d.beta_min_deg + d.beta_max_deg);
  for (double e : {0.01, 0.0}) {
    auto below = [&](double x) { return e > 0 ? x - e : std::nextafter(x, -kInf); };
    auto above = [&](double x) { return e > 0 ? x + e : std::nextafter(x, kInf); };
    q.push_back({below(d.alpha_min_deg), mid_b, sid0});
    q.push_back({above(d.alpha_max_deg), mid_b, sid0});
    q.push_back({mid_a, below(d.beta_min_deg), sid0});
    q.push_back({mid_a, above(d.beta_max_deg), sid0});
    q.push_back({above(d.alpha_max_deg), above(d.beta_max_deg), sid0});
  }
  // Far outside the angles: the models still answer, flagged.
  q.push_back({180.0, 0.0, sid0});
  q.push_back({-179.5, 89.0, sid0});
  q.push_back({mid_a, -120.0, sid0});
  // Away from every calibrated view (matters for M1 and PER_VIEW).
  q.push_back({7.5, -5.0, sid0});
  q.push_back({-37.25, 13.5, sid0});
  // Other SIDs: a FIXED model answers within sid_tol_mm only.
  if (fixed) {
    q.push_back({mid_a, mid_b, m.sid_cal_mm + d.sid_tol_mm});
    q.push_back({mid_a, mid_b, m.sid_cal_mm - d.sid_tol_mm});
    q.push_back({mid_a, mid_b, m.sid_cal_mm + d.sid_tol_mm + 0.001});
    q.push_back({mid_a, mid_b, m.sid_cal_mm - 150.0});
    q.push_back({mid_a, mid_b, m.sid_cal_mm + 200.0});
  } else if (m.kind == ModelKind::PerView) {
    q.push_back({0.0, 0.0, 1000.0 + d.sid_tol_mm});
    q.push_back({0.0, 0.0, 1000.0 + d.sid_tol_mm + 0.01});
    q.push_back({0.0, 0.0, 1075.0});
    q.push_back({45.0, -20.0, 1000.0});  // nearest at this SID is another view
  } else {
    for (double s : {d.sid_min_mm - 0.01, d.sid_max_mm + 0.01, 700.0, 1500.0, 1037.125})
      q.push_back({mid_a, mid_b, s});
    // At and below sid = -delta f would be <= 0: status 2 (section 5.3).
    for (double s : {-m.delta_mm, -m.delta_mm - 1.0, -1e6}) q.push_back({mid_a, mid_b, s});
  }
  // Non-finite inputs: always status 1.
  for (double bad : {kNaN, kInf, -kInf}) {
    q.push_back({bad, mid_b, sid0});
    q.push_back({mid_a, bad, sid0});
    q.push_back({mid_a, mid_b, bad});
  }
  return q;
}

// %a: the exact bits, no decimal rounding. Non-finite values become C99 macros.
std::string c_double(double v) {
  if (std::isnan(v)) return "NAN";
  if (std::isinf(v)) return v > 0 ? "INFINITY" : "-INFINITY";
  char s[48];
  std::snprintf(s, sizeof s, "%a", v);
  return s;
}

void put_array(std::string& out, const double* v, int n) {
  out += "{";
  for (int i = 0; i < n; ++i) out += (i ? ", " : "") + c_double(v[i]);
  out += "}";
}

void put_mat(std::string& out, const Mat3& m) {
  double v[9];
  for (int i = 0; i < 9; ++i) v[i] = m(i / 3, i % 3);
  put_array(out, v, 9);
}

struct Golden {
  std::string name;
  Model model;
};

// One generated C file: the blobs as arrays and the queries with reference_eval's results;
// `table` names the golden_model array it defines. Also writes each blob and its twin into
// blob_dir. Returns the number of queries.
std::size_t write_golden_c(const std::vector<Golden>& models, const std::string& version,
                           const std::filesystem::path& blob_dir, const std::string& table_name,
                           const std::filesystem::path& c_path) {
  std::string c =
      "/* Golden vectors of carm blob format " + version +
      ". GENERATED by tools/golden/make_golden.cpp:\n"
      " * do not edit. Regenerate from the build tree with\n"
      " *   cmake --build BUILD --target carm-make-golden && BUILD/bin/carm-make-golden "
      "--out-dir SOURCE\n"
      " * Each blob is a complete .carm file written by the C++ writer (also in\n"
      " * tests/golden/v" + version + "); each query's expected values come from reference_eval\n"
      " * (fitter/model) on the model read back from that blob. Doubles are hex floats, exact. "
      "*/\n"
      "#include <math.h>\n\n#include \"golden.h\"\n";
  std::string table = "\nconst golden_model " + table_name + "[] = {\n";
  std::size_t total_queries = 0;
  for (const Golden& g : models) {
    write_model_files(g.model, (blob_dir / (g.name + ".carm")).string());
    const std::vector<std::uint8_t> blob = encode_blob(g.model);
    const Model m = decode_blob(blob);  // evaluate exactly what a reader sees
    c += "\nstatic const unsigned char blob_" + g.name + "[" + std::to_string(blob.size()) +
         "] = {";
    for (std::size_t i = 0; i < blob.size(); ++i) {
      char hex[8];
      std::snprintf(hex, sizeof hex, "0x%02x", blob[i]);
      c += (i % 12 == 0 ? "\n  " : " ") + std::string(hex) + (i + 1 < blob.size() ? "," : "");
    }
    c += "\n};\n\n/* alpha, beta, sid, status, flags, K, R, t, P, source_w, detector_centre_w "
         "*/\n";
    c += "static const golden_query queries_" + g.name + "[] = {\n";
    const std::vector<Query> qs = queries_for(m);
    for (const Query& q : qs) {
      Pose p;
      const EvalStatus st = reference_eval(m, q.alpha, q.beta, q.sid, &p);
      const int status = st == EvalStatus::Ok ? 0 : st == EvalStatus::BadInput ? 1 : 2;
      if (status != 0) {  // no result: all zeros in the table
        p = Pose{};
        p.K.setZero();
        p.R.setZero();
      }
      c += "  {" + c_double(q.alpha) + ", " + c_double(q.beta) + ", " + c_double(q.sid) + ", " +
           std::to_string(status) + ", " + std::to_string(status ? 0u : p.flags) + "u,\n   ";
      put_mat(c, p.K);
      c += ",\n   ";
      put_mat(c, p.R);
      c += ",\n   ";
      put_array(c, p.t.data(), 3);
      c += ",\n   ";
      double P[12];
      for (int i = 0; i < 12; ++i) P[i] = p.P(i / 4, i % 4);
      put_array(c, P, 12);
      c += ",\n   ";
      put_array(c, p.source_w.data(), 3);
      c += ",\n   ";
      put_array(c, p.detector_centre_w.data(), 3);
      c += "},\n";
    }
    c += "};\n";
    total_queries += qs.size();
    table += "  {\"" + g.name + "\", " + std::to_string(static_cast<int>(g.model.kind)) +
             ", blob_" + g.name + ", sizeof blob_" + g.name + ", queries_" + g.name +
             ", sizeof queries_" + g.name + " / sizeof queries_" + g.name + "[0]},\n";
  }
  table += "};\n\nconst size_t " + table_name.substr(0, table_name.find("models")) +
           "model_count" + table_name.substr(table_name.find("models") + 6) + " = sizeof " +
           table_name + " / sizeof " + table_name + "[0];\n";
  write_file_atomic(c_path.string(), c + table);
  return total_queries;
}

}  // namespace

int main(int argc, char** argv) {
  std::string out_dir;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--out-dir" && i + 1 < argc)
      out_dir = argv[++i];
    else {
      std::cerr << "usage: carm-make-golden --out-dir DIR\n"
                   "  writes DIR/tests/golden/v1.0/*.carm|.json, DIR/tests/golden/v1.1/*, "
                   "DIR/tests/golden/v1.2/*, DIR/tests/runtime/golden/golden_v1.c, "
                   "golden_v1_1.c and golden_v1_2.c\n";
      return 2;
    }
  }
  if (out_dir.empty()) {
    std::cerr << "carm-make-golden: --out-dir DIR is required (the source tree to update it)\n";
    return 2;
  }
  try {
    namespace fs = std::filesystem;
    const fs::path golden = fs::path(out_dir) / "tests" / "golden";
    const fs::path c_dir = fs::path(out_dir) / "tests" / "runtime" / "golden";
    fs::create_directories(golden / "v1.0");
    fs::create_directories(golden / "v1.1");
    fs::create_directories(golden / "v1.2");
    fs::create_directories(c_dir);

    // 1.0: exactly as the 1.0 generator wrote them (never changed); 1.1: the flex kind;
    // 1.2: mirrored read-outs.
    const std::vector<Golden> v1_0 = {{"m1_12views", make_m1()},
                                      {"m2_deg2", make_m2()},
                                      {"m3_deg4", make_m3()},
                                      {"dumay", make_dumay()},
                                      {"per_view", make_per_view()}};
    const std::vector<Golden> v1_1 = {{"flex_poly", make_flex_poly()},
                                      {"flex_gravity", make_flex_gravity()}};
    const std::vector<Golden> v1_2 = {{"m3_mirrored_u", make_m3_mirrored_u()},
                                      {"flex_poly_mirrored_v", make_flex_poly_mirrored_v()}};
    const std::size_t n =
        write_golden_c(v1_0, "1.0", golden / "v1.0", "golden_models", c_dir / "golden_v1.c") +
        write_golden_c(v1_1, "1.1", golden / "v1.1", "golden_models_v1_1",
                       c_dir / "golden_v1_1.c") +
        write_golden_c(v1_2, "1.2", golden / "v1.2", "golden_models_v1_2",
                       c_dir / "golden_v1_2.c");
    std::cout << "carm-make-golden: " << v1_0.size() + v1_1.size() + v1_2.size() << " models, " << n
              << " queries -> " << out_dir << "\n";
  } catch (const std::exception& e) {
    std::cerr << "carm-make-golden: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
