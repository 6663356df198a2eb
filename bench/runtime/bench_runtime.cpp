// Runtime benchmark: one full evaluation (alpha, beta, SID -> K, R, t, P, source, detector
// centre, flags) of an M3 model with degree-4 principal-point polynomials, timed for
//   - carm_eval (the C99 runtime),
//   - carm::fit::reference_eval (fitter/model: the straightforward Eigen implementation),
//   - lean_eigen_eval below (hand-written Eigen with fixed-size 4x4 matrices),
// all in the same run, over the same sweep of inputs. Prints medians and the two ratios.
//
//   carm_bench_runtime [--blob FILE.carm] [--reps N] [--only runtime|reference|lean N]
//
// --only runs just one implementation N times over the sweep and prints nothing else: the
// mode bench/runtime/count_instructions.sh uses under callgrind.
#include "blob/blob.hpp"
#include "carm/carm.h"
#include "model/model.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

namespace {

using carm::fit::Mat3;
using carm::fit::Mat34;
using carm::fit::Mat4;
using carm::fit::Model;
using carm::fit::Vec3;

#ifndef CARM_BENCH_DEFAULT_BLOB
#define CARM_BENCH_DEFAULT_BLOB ""
#endif

constexpr double kDegToRad = 3.14159265358979323846 / 180.0;

// ---- the lean Eigen baseline -------------------------------------------------------------

// What a careful C++ programmer would write with Eigen for M3: fixed-size 4x4 transforms
// composed as in MODEL.md, the rigid inverse by blocks, the polynomials by running powers
// (no heap, no std::pow). Precomputes nothing that depends on the model beyond the 4x4s.
struct LeanModel {
  Mat4 E0 = Mat4::Identity(), Eac = Mat4::Identity();
  Vec3 a = Vec3::UnitY(), p = Vec3::Zero();
  double r = 0, k = 0, delta = 0, pitch = 0, uc = 0, vc = 0;
  int deg_u = 0, deg_v = 0;
  double ac = 0, inv_as = 1, bc = 0, inv_bs = 1;
  double cu[28] = {}, cv[28] = {};
  double amin = 0, amax = 0, bmin = 0, bmax = 0, smin = 0, smax = 0;
};

LeanModel make_lean(const Model& m) {
  LeanModel l;
  l.E0.topLeftCorner<3, 3>() = m.kin.E0_R;
  l.E0.topRightCorner<3, 1>() = m.kin.E0_t;
  l.Eac.topLeftCorner<3, 3>() = m.kin.Eac;
  l.a = m.kin.a;
  l.p = m.kin.p;
  l.r = m.kin.r;
  l.k = m.k_px_per_mm;
  l.delta = m.delta_mm;
  l.pitch = m.pixel_pitch_mm;
  l.uc = 0.5 * (m.image_width - 1.0);
  l.vc = 0.5 * (m.image_height - 1.0);
  l.deg_u = m.u0_poly.degree;
  l.deg_v = m.v0_poly.degree;
  l.ac = m.u0_poly.alpha_c;
  l.inv_as = 1.0 / m.u0_poly.alpha_s;
  l.bc = m.u0_poly.beta_c;
  l.inv_bs = 1.0 / m.u0_poly.beta_s;
  std::copy(m.u0_poly.coef.begin(), m.u0_poly.coef.end(), l.cu);
  std::copy(m.v0_poly.coef.begin(), m.v0_poly.coef.end(), l.cv);
  l.amin = m.domain.alpha_min_deg;
  l.amax = m.domain.alpha_max_deg;
  l.bmin = m.domain.beta_min_deg;
  l.bmax = m.domain.beta_max_deg;
  l.smin = m.domain.sid_min_mm;
  l.smax = m.domain.sid_max_mm;
  return l;
}

double lean_poly(const double* c, int degree, double x, double y) {
  double xp[7] = {1.0}, yp[7] = {1.0};  // powers x^i, y^i; degree <= 6 (blob format)
  for (int i = 1; i <= degree; ++i) {
    xp[i] = xp[i - 1] * x;
    yp[i] = yp[i - 1] * y;
  }
  double s = 0.0;
  for (int n = 0, j = 0; n <= degree; ++n)
    for (int m = 0; m <= n; ++m, ++j) s += c[j] * xp[n - m] * yp[m];
  return s;
}

// Same pose convention as reference_eval. The polynomials use the same parameters for
// both coordinates; reference models (MODEL.md (24)) share alpha_c/s, beta_c/s.
__attribute__((noinline)) void lean_eigen_eval(const LeanModel& m, double alpha, double beta,
                                               double sid, carm::fit::Pose* out) {
  Mat4 Ea = Mat4::Identity();
  const Mat3 Ra = Eigen::AngleAxisd(alpha * kDegToRad, m.a).toRotationMatrix();
  Ea.topLeftCorner<3, 3>() = Ra;
  Ea.topRightCorner<3, 1>() = m.p - Ra * m.p;
  const double b = beta * kDegToRad, cb = std::cos(b), sb = std::sin(b);
  Mat4 Eb = Mat4::Identity();
  Eb(1, 1) = cb;
  Eb(1, 2) = -sb;
  Eb(2, 1) = sb;
  Eb(2, 2) = cb;
  Eb(1, 3) = m.r * sb;
  Eb(2, 3) = m.r - m.r * cb;
  const Mat4 T = m.E0 * Ea * Eb * m.Eac;
  out->R = T.topLeftCorner<3, 3>().transpose();
  out->t = -out->R * T.topRightCorner<3, 1>();
  const double f = m.k * (sid + m.delta);
  const double x = (alpha - m.ac) * m.inv_as, y = (beta - m.bc) * m.inv_bs;
  const double u0 = lean_poly(m.cu, m.deg_u, x, y), v0 = lean_poly(m.cv, m.deg_v, x, y);
  out->K << f, 0, u0, 0, f, v0, 0, 0, 1;
  out->P.leftCols<3>() = out->K * out->R;
  out->P.col(3) = out->K * out->t;
  out->source_w = T.topRightCorner<3, 1>();
  const double z = f * m.pitch;
  const Vec3 centre_cam((m.uc - u0) / f * z, (m.vc - v0) / f * z, z);
  out->detector_centre_w = T.topLeftCorner<3, 3>() * centre_cam + out->source_w;
  out->flags = (alpha < m.amin || alpha > m.amax || beta < m.bmin || beta > m.bmax ||
                sid < m.smin || sid > m.smax)
                   ? carm::fit::kOutsideDomain
                   : 0u;
}

// ---- the M3 model when no golden blob is at hand -----------------------------------------

// Hand-chosen, non-ideal parameters of the kind make_golden uses: a tilted axis, offset p,
// E0 far from identity, a slightly tilted detector, degree-4 polynomials.
Model fallback_m3_deg4() {
  Model m;
  m.kind = carm::fit::ModelKind::M3;
  m.image_width = 1024;
  m.image_height = 1024;
  m.pixel_pitch_mm = 0.3;
  m.kin.E0_R = Eigen::AngleAxisd(0.7, Vec3(0.3, -0.8, 0.5).normalized()).toRotationMatrix();
  m.kin.E0_t = Vec3(120.0, -45.0, 300.0);
  m.kin.r = 780.0;
  m.kin.a = Vec3(0.02, 0.999, -0.03).normalized();
  m.kin.p = Vec3(4.0, -3.0, 760.0);
  m.kin.Eac = Eigen::AngleAxisd(0.01, Vec3(1, 0.2, 0.1).normalized()).toRotationMatrix();
  m.focal_kind = carm::fit::FocalKind::LinearSid;
  m.k_px_per_mm = 3.3;
  m.delta_mm = 12.0;
  for (carm::fit::AnglePoly* poly : {&m.u0_poly, &m.v0_poly}) {
    poly->degree = 4;
    poly->alpha_c = 0.0;
    poly->alpha_s = 45.0;
    poly->beta_c = 0.0;
    poly->beta_s = 30.0;
    poly->coef.assign(15, 0.0);
  }
  const double cu[15] = {512.3, 4.1, -2.2, 1.3, 0.4, -0.7, 0.21, -0.13, 0.05, 0.08,
                         0.03, -0.02, 0.015, -0.01, 0.007};
  for (int j = 0; j < 15; ++j) {
    m.u0_poly.coef[j] = cu[j];
    m.v0_poly.coef[j] = (j == 0 ? 508.9 : -0.8 * cu[j] + 0.01 * j);
  }
  m.domain.alpha_min_deg = -90.0;
  m.domain.alpha_max_deg = 90.0;
  m.domain.beta_min_deg = -40.0;
  m.domain.beta_max_deg = 40.0;
  m.domain.sid_min_mm = 900.0;
  m.domain.sid_max_mm = 1200.0;
  for (double a = -90.0; a <= 90.0; a += 30.0)
    for (double b = -40.0; b <= 40.0; b += 20.0) m.domain.views.push_back({a, b, 1000.0});
  m.meta.device = "bench fallback";
  m.meta.phantom = "none";
  m.meta.fitter_version = "bench";
  return m;
}

std::vector<std::uint8_t> read_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return {};
  return std::vector<std::uint8_t>(std::istreambuf_iterator<char>(in), {});
}

// ---- timing ------------------------------------------------------------------------------

struct Query {
  double alpha, beta, sid;
};

double checksum_pose(const carm_pose& p) {
  return p.P[0][0] + p.P[1][3] + p.P[2][2] + p.K[0][2] + p.detector_centre_w[2] + p.flags;
}
double checksum_pose(const carm::fit::Pose& p) {
  return p.P(0, 0) + p.P(1, 3) + p.P(2, 2) + p.K(0, 2) + p.detector_centre_w.z() + p.flags;
}

volatile double g_sink;  // keeps every evaluation observable

struct Runner {
  const carm_model* rt;
  const Model* ref;
  const LeanModel* lean;
  const std::vector<Query>* q;

  void runtime() const {
    double s = 0.0;
    carm_pose pose;
    for (const Query& x : *q)
      if (carm_eval(rt, x.alpha, x.beta, x.sid, &pose) == CARM_OK) s += checksum_pose(pose);
    g_sink = s;
  }
  void reference() const {
    double s = 0.0;
    carm::fit::Pose pose;
    for (const Query& x : *q)
      if (carm::fit::reference_eval(*ref, x.alpha, x.beta, x.sid, &pose) ==
          carm::fit::EvalStatus::Ok)
        s += checksum_pose(pose);
    g_sink = s;
  }
  void lean_eigen() const {
    double s = 0.0;
    carm::fit::Pose pose;
    for (const Query& x : *q) {
      lean_eigen_eval(*lean, x.alpha, x.beta, x.sid, &pose);
      s += checksum_pose(pose);
    }
    g_sink = s;
  }
};

template <class F>
double ns_per_eval(F&& f, std::size_t n) {
  const auto t0 = std::chrono::steady_clock::now();
  f();
  const auto t1 = std::chrono::steady_clock::now();
  return std::chrono::duration<double, std::nano>(t1 - t0).count() / static_cast<double>(n);
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

double rel_diff(double x, double y, double scale) {
  return std::fabs(x - y) / std::max(1.0, scale);
}

void usage() {
  std::fprintf(stderr,
               "usage: carm_bench_runtime [--blob FILE.carm] [--reps N]"
               " [--only runtime|reference|lean N]\n");
}

}  // namespace

int main(int argc, char** argv) {
  std::string blob_path = CARM_BENCH_DEFAULT_BLOB;
  int reps = 101;
  std::string only;
  long only_count = 0;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--blob" && i + 1 < argc) {
      blob_path = argv[++i];
    } else if (a == "--reps" && i + 1 < argc) {
      reps = std::atoi(argv[++i]);
    } else if (a == "--only" && i + 2 < argc) {
      only = argv[++i];
      only_count = std::atol(argv[++i]);
    } else {
      usage();
      return 2;
    }
  }
  if (reps < 1) reps = 1;

  // The model: the golden m3_deg4 blob when present, else one built here.
  std::vector<std::uint8_t> bytes = blob_path.empty() ? std::vector<std::uint8_t>{}
                                                      : read_file(blob_path);
  std::string source = blob_path;
  if (bytes.empty()) {
    bytes = carm::fit::encode_blob(fallback_m3_deg4());
    source = "built in bench_runtime.cpp (no golden blob found at '" + blob_path + "')";
  }
  Model model;
  try {
    model = carm::fit::decode_blob(bytes);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "carm_bench_runtime: %s: %s\n", source.c_str(), e.what());
    return 1;
  }
  static carm_model rt;
  size_t bad = 0;
  const carm_status st = carm_load(&rt, bytes.data(), bytes.size(), &bad);
  if (st != CARM_OK) {
    std::fprintf(stderr, "carm_bench_runtime: carm_load(%s): %s at byte %zu\n",
                 source.c_str(), carm_status_name(st), bad);
    return 1;
  }
  if (model.kind != carm::fit::ModelKind::M3) {
    std::fprintf(stderr, "carm_bench_runtime: %s is not an M3 model\n", source.c_str());
    return 1;
  }
  const LeanModel lean = make_lean(model);

  // A sweep over the calibrated domain (and 10% beyond), fixed seed.
  std::vector<Query> queries(4096);
  std::uint64_t state = 0x9E3779B97F4A7C15ull;
  auto uniform = [&state](double lo, double hi) {
    state = state * 6364136223846793005ull + 1442695040888963407ull;
    return lo + (hi - lo) * static_cast<double>(state >> 11) * (1.0 / 9007199254740992.0);
  };
  const carm::fit::Domain& d = model.domain;
  const double da = 0.1 * (d.alpha_max_deg - d.alpha_min_deg);
  const double db = 0.1 * (d.beta_max_deg - d.beta_min_deg);
  const double ds = 0.1 * (d.sid_max_mm - d.sid_min_mm);
  for (Query& q : queries)
    q = {uniform(d.alpha_min_deg - da, d.alpha_max_deg + da),
         uniform(d.beta_min_deg - db, d.beta_max_deg + db),
         uniform(d.sid_min_mm - ds, d.sid_max_mm + ds)};

  const Runner run{&rt, &model, &lean, &queries};
  if (!only.empty()) {
    for (long i = 0; i < only_count; ++i) {
      if (only == "runtime") run.runtime();
      else if (only == "reference") run.reference();
      else if (only == "lean") run.lean_eigen();
      else {
        usage();
        return 2;
      }
    }
    return 0;
  }

  // Agreement first: a fast wrong answer is worth nothing.
  double worst_rt = 0.0, worst_lean = 0.0;
  for (const Query& q : queries) {
    carm_pose a;
    carm::fit::Pose ref, ln;
    if (carm_eval(&rt, q.alpha, q.beta, q.sid, &a) != CARM_OK ||
        carm::fit::reference_eval(model, q.alpha, q.beta, q.sid, &ref) !=
            carm::fit::EvalStatus::Ok) {
      std::fprintf(stderr, "carm_bench_runtime: an evaluation failed at (%g, %g, %g)\n",
                   q.alpha, q.beta, q.sid);
      return 1;
    }
    lean_eigen_eval(lean, q.alpha, q.beta, q.sid, &ln);
    const double scale = ref.P.cwiseAbs().maxCoeff();
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 4; ++j) {
        worst_rt = std::max(worst_rt, rel_diff(a.P[i][j], ref.P(i, j), scale));
        worst_lean = std::max(worst_lean, rel_diff(ln.P(i, j), ref.P(i, j), scale));
      }
    if (a.flags != ref.flags || ln.flags != ref.flags) {
      std::fprintf(stderr, "carm_bench_runtime: flags differ at (%g, %g, %g)\n", q.alpha,
                   q.beta, q.sid);
      return 1;
    }
  }

  constexpr double kAgreeRel = 1e-9;  // the runtime's golden tolerance (tests/runtime/check.h)
  if (!(worst_rt <= kAgreeRel) || !(worst_lean <= kAgreeRel)) {
    std::fprintf(stderr,
                 "carm_bench_runtime: disagreement with reference_eval: runtime %.3g, lean "
                 "%.3g (limit %.0e)\n",
                 worst_rt, worst_lean, kAgreeRel);
    return 1;
  }

  // Interleaved repetitions, so that a slow moment of the machine hits all three alike.
  std::vector<double> t_rt, t_ref, t_lean;
  const std::size_t n = queries.size();
  run.runtime();  // warm caches and branch predictors
  run.reference();
  run.lean_eigen();
  for (int r = 0; r < reps; ++r) {
    t_rt.push_back(ns_per_eval([&] { run.runtime(); }, n));
    t_ref.push_back(ns_per_eval([&] { run.reference(); }, n));
    t_lean.push_back(ns_per_eval([&] { run.lean_eigen(); }, n));
  }
  const double m_rt = median(t_rt), m_ref = median(t_ref), m_lean = median(t_lean);

  std::printf("carm runtime benchmark: M3, degree %d/%d polynomials\n", model.u0_poly.degree,
              model.v0_poly.degree);
  std::printf("  model: %s\n", source.c_str());
  std::printf("  sweep: %zu queries over the domain +-10%%, %d interleaved repetitions\n", n,
              reps);
  std::printf("  agreement with reference_eval (max |dP| / max(1, max|P|)): runtime %.2e,"
              " lean Eigen %.2e\n",
              worst_rt, worst_lean);
  std::printf("  median ns per eval:  carm_eval %8.1f   reference_eval %8.1f   lean Eigen %8.1f\n",
              m_rt, m_ref, m_lean);
  std::printf("  ratio carm_eval / reference_eval  = %.3f   (goal <= 0.5)\n", m_rt / m_ref);
  std::printf("  ratio carm_eval / lean Eigen 4x4  = %.3f   (goal <= 0.5)\n", m_rt / m_lean);
  std::printf("  carm_eval median %.3f us           (goal <= 0.25 us)\n", m_rt * 1e-3);
  std::printf("  sizeof(carm_model) = %zu bytes     (goal <= 4096), sizeof(carm_pose) = %zu\n",
              sizeof(carm_model), sizeof(carm_pose));
  return 0;
}
