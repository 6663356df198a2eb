// The lean Eigen baseline of bench_runtime.cpp: what a careful C++ programmer would write
// with Eigen for M3. lean_eigen.cpp is compiled twice, at -O2 and at -O3 (CMakeLists.txt),
// into the namespaces declared here, so that one run times both against the runtime built
// with the same flags.
#ifndef CARM_BENCH_LEAN_EIGEN_HPP
#define CARM_BENCH_LEAN_EIGEN_HPP

#include "model/model.hpp"

namespace carm_bench {

// Fixed-size 4x4 transforms composed as in MODEL.md, the rigid inverse by blocks, the
// polynomials by running powers (no heap, no std::pow). Precomputes nothing that depends
// on the model beyond the 4x4s.
struct LeanModel {
  carm::fit::Mat4 E0 = carm::fit::Mat4::Identity(), Eac = carm::fit::Mat4::Identity();
  carm::fit::Vec3 a = carm::fit::Vec3::UnitY(), p = carm::fit::Vec3::Zero();
  double r = 0, k = 0, delta = 0, pitch = 0, uc = 0, vc = 0;
  int deg_u = 0, deg_v = 0;
  double ac = 0, inv_as = 1, bc = 0, inv_bs = 1;
  double cu[28] = {}, cv[28] = {};
  double amin = 0, amax = 0, bmin = 0, bmax = 0, smin = 0, smax = 0;
};

LeanModel make_lean(const carm::fit::Model& m);

}  // namespace carm_bench

// One evaluation, same pose convention as reference_eval; one copy per optimisation level.
#define CARM_BENCH_DECLARE_LEAN(ns)                                                         \
  namespace ns {                                                                            \
  void lean_eigen_eval(const carm_bench::LeanModel& m, double alpha, double beta, double sid, \
                       carm::fit::Pose* out);                                               \
  }
CARM_BENCH_DECLARE_LEAN(carm_bench_lean_o2)
CARM_BENCH_DECLARE_LEAN(carm_bench_lean_o3)
#undef CARM_BENCH_DECLARE_LEAN

// carm_eval compiled at -O2 and at -O3 (runtime/carm_eval.c, renamed by CMakeLists.txt);
// they read the same carm_model that carm_load fills.
#include "carm/carm.h"
extern "C" {
carm_status carm_bench_eval_o2(const carm_model* m, double alpha_deg, double beta_deg,
                               double sid_mm, carm_pose* out);
carm_status carm_bench_eval_o3(const carm_model* m, double alpha_deg, double beta_deg,
                               double sid_mm, carm_pose* out);
}

#endif
