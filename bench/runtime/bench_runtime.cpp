// Runtime benchmark: one full evaluation (alpha, beta, SID -> K, R, t, P, source, detector
// centre, flags) of an M3 model with degree-4 principal-point polynomials, timed for
//   - carm_eval (the C99 runtime) compiled at -O2 and at -O3 (carm_bench_eval_o2 / _o3:
//     runtime/carm_eval.c built twice by CMakeLists.txt),
//   - lean_eigen_eval (lean_eigen.cpp: hand-written Eigen with fixed-size 4x4 matrices),
//     also compiled at -O2 and at -O3,
//   - carm::fit::reference_eval (fitter/model: the straightforward Eigen implementation),
// all in the same run, over the same sweep of inputs, interleaved. Prints medians and the
// ratios runtime / lean at each level, so that both come from one run.
//
//   carm_bench_runtime [--blob FILE.carm] [--reps N] [--only NAME N]
//
// NAME: runtime_o2, runtime_o3, lean_o2, lean_o3, reference (runtime = runtime_o3, lean =
// lean_o3). --only runs just that implementation N times over the sweep and prints nothing
// else: the mode bench/runtime/count_instructions.sh uses under callgrind.
#include "blob/blob.hpp"
#include "carm/carm.h"
#include "lean_eigen.hpp"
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

using carm::fit::Model;
using carm::fit::Vec3;
using carm_bench::LeanModel;

#ifndef CARM_BENCH_DEFAULT_BLOB
#define CARM_BENCH_DEFAULT_BLOB ""
#endif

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

using RuntimeEval = carm_status (*)(const carm_model*, double, double, double, carm_pose*);
using LeanEval = void (*)(const LeanModel&, double, double, double, carm::fit::Pose*);

struct Runner {
  const carm_model* rt;
  const Model* ref;
  const LeanModel* lean;
  const std::vector<Query>* q;

  void runtime(RuntimeEval eval) const {
    double s = 0.0;
    carm_pose pose;
    for (const Query& x : *q)
      if (eval(rt, x.alpha, x.beta, x.sid, &pose) == CARM_OK) s += checksum_pose(pose);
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
  void lean_eigen(LeanEval eval) const {
    double s = 0.0;
    carm::fit::Pose pose;
    for (const Query& x : *q) {
      eval(*lean, x.alpha, x.beta, x.sid, &pose);
      s += checksum_pose(pose);
    }
    g_sink = s;
  }
};

// The four timed variants besides the reference, by the names --only takes.
struct Variant {
  const char* name;
  RuntimeEval rt;  // or
  LeanEval lean;
};
const Variant kVariants[] = {
    {"runtime_o2", carm_bench_eval_o2, nullptr},
    {"runtime_o3", carm_bench_eval_o3, nullptr},
    {"lean_o2", nullptr, carm_bench_lean_o2::lean_eigen_eval},
    {"lean_o3", nullptr, carm_bench_lean_o3::lean_eigen_eval},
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
               " [--only runtime_o2|runtime_o3|lean_o2|lean_o3|reference N]\n");
}

}  // namespace

namespace carm_bench {

LeanModel make_lean(const carm::fit::Model& m) {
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

}  // namespace carm_bench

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
  const LeanModel lean = carm_bench::make_lean(model);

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
    if (only == "runtime") only = "runtime_o3"; // the names of earlier versions
    if (only == "lean") only = "lean_o3";
    const Variant* v = nullptr;
    for (const Variant& x : kVariants)
      if (only == x.name) v = &x;
    if (!v && only != "reference") {
      usage();
      return 2;
    }
    for (long i = 0; i < only_count; ++i) {
      if (!v) run.reference();
      else if (v->rt) run.runtime(v->rt);
      else run.lean_eigen(v->lean);
    }
    return 0;
  }

  // Agreement first: a fast wrong answer is worth nothing. Every variant against the
  // reference; the two builds of carm_eval also against each other, bit for bit.
  double worst[4] = {0, 0, 0, 0};
  for (const Query& q : queries) {
    carm::fit::Pose ref;
    if (carm::fit::reference_eval(model, q.alpha, q.beta, q.sid, &ref) !=
        carm::fit::EvalStatus::Ok) {
      std::fprintf(stderr, "carm_bench_runtime: reference_eval failed at (%g, %g, %g)\n",
                   q.alpha, q.beta, q.sid);
      return 1;
    }
    const double scale = ref.P.cwiseAbs().maxCoeff();
    carm_pose a[2];
    std::memset(a, 0, sizeof a);  // padding included: the two are compared with memcmp
    for (int k = 0; k < 4; ++k) {
      const Variant& v = kVariants[k];
      double P[3][4];
      std::uint32_t flags;
      if (v.rt) {
        if (v.rt(&rt, q.alpha, q.beta, q.sid, &a[k]) != CARM_OK) {
          std::fprintf(stderr, "carm_bench_runtime: %s failed at (%g, %g, %g)\n", v.name,
                       q.alpha, q.beta, q.sid);
          return 1;
        }
        std::memcpy(P, a[k].P, sizeof P);
        flags = a[k].flags;
      } else {
        carm::fit::Pose ln;
        v.lean(lean, q.alpha, q.beta, q.sid, &ln);
        for (int i = 0; i < 3; ++i)
          for (int j = 0; j < 4; ++j) P[i][j] = ln.P(i, j);
        flags = ln.flags;
      }
      for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 4; ++j)
          worst[k] = std::max(worst[k], rel_diff(P[i][j], ref.P(i, j), scale));
      if (flags != ref.flags) {
        std::fprintf(stderr, "carm_bench_runtime: %s: flags differ at (%g, %g, %g)\n", v.name,
                     q.alpha, q.beta, q.sid);
        return 1;
      }
    }
    if (std::memcmp(&a[0], &a[1], sizeof a[0]) != 0) {
      std::fprintf(stderr, "carm_bench_runtime: carm_eval at -O2 and -O3 differ at (%g, %g, %g)\n",
                   q.alpha, q.beta, q.sid);
      return 1;
    }
  }

  constexpr double kAgreeRel = 1e-9;  // the runtime's golden tolerance (tests/runtime/check.h)
  for (int k = 0; k < 4; ++k)
    if (!(worst[k] <= kAgreeRel)) {
      std::fprintf(stderr,
                   "carm_bench_runtime: %s disagrees with reference_eval: %.3g (limit %.0e)\n",
                   kVariants[k].name, worst[k], kAgreeRel);
      return 1;
    }

  // Interleaved repetitions, so that a slow moment of the machine hits all five alike.
  std::vector<double> t[4], t_ref;
  const std::size_t n = queries.size();
  auto run_variant = [&](int k) {
    const Variant& v = kVariants[k];
    if (v.rt) run.runtime(v.rt);
    else run.lean_eigen(v.lean);
  };
  for (int k = 0; k < 4; ++k) run_variant(k);  // warm caches and branch predictors
  run.reference();
  for (int r = 0; r < reps; ++r) {
    for (int k = 0; k < 4; ++k) t[k].push_back(ns_per_eval([&] { run_variant(k); }, n));
    t_ref.push_back(ns_per_eval([&] { run.reference(); }, n));
  }
  double m[4];
  for (int k = 0; k < 4; ++k) m[k] = median(t[k]);
  const double m_ref = median(t_ref);

  std::printf("carm runtime benchmark: M3, degree %d/%d polynomials\n", model.u0_poly.degree,
              model.v0_poly.degree);
  std::printf("  model: %s\n", source.c_str());
  std::printf("  sweep: %zu queries over the domain +-10%%, %d interleaved repetitions\n", n,
              reps);
  std::printf("  agreement with reference_eval (max |dP| / max(1, max|P|)): runtime %.2e /"
              " %.2e (-O2 / -O3, bit-identical), lean Eigen %.2e / %.2e\n",
              worst[0], worst[1], worst[2], worst[3]);
  std::printf("  median ns per eval:        -O2        -O3\n");
  std::printf("    carm_eval           %8.1f   %8.1f\n", m[0], m[1]);
  std::printf("    lean Eigen 4x4      %8.1f   %8.1f\n", m[2], m[3]);
  std::printf("    reference_eval      %8.1f   (the build's flags)\n", m_ref);
  std::printf("  ratio carm_eval / lean Eigen 4x4 at -O2 = %.3f   (goal <= 0.5)\n", m[0] / m[2]);
  std::printf("  ratio carm_eval / lean Eigen 4x4 at -O3 = %.3f   (goal <= 0.5)\n", m[1] / m[3]);
  std::printf("  ratio carm_eval / reference_eval  = %.3f / %.3f (-O2 / -O3 runtime; goal <= 0.5)\n",
              m[0] / m_ref, m[1] / m_ref);
  std::printf("  carm_eval median %.3f us at -O3    (goal <= 0.25 us)\n", m[1] * 1e-3);
  std::printf("  sizeof(carm_model) = %zu bytes     (goal <= 4096), sizeof(carm_pose) = %zu\n",
              sizeof(carm_model), sizeof(carm_pose));
  return 0;
}
