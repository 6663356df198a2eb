// The baselines of calibrate(data, opt, kinds, out): the Dumay and per-view fits, started
// from the main run's M1 stage. Each runs on a FitContext of its own with the options
// calibrate() would have used for its kind, so its figures are the ones a separate
// calibrate() of that kind gives (its own initialisation and M1 stage are the same
// computation as the main run's: they do not depend on the kind).
#include <chrono>

#include "calib/fit_tools.hpp"

namespace carm::fit {

BaselineFit FitContext::baseline(const BaselineRequest& req, const Fit& m1,
                                 const std::vector<int>& views, const AnglePoly& frame1,
                                 double sid_main, const PerViewSet* m1_cams) const {
  const auto t0 = std::chrono::steady_clock::now();
  BaselineFit out;
  out.kind = req.kind;
  if (!req.refused.empty()) {
    out.error = req.refused;
    return out;
  }
  FitOptions o = opt_;
  o.kind = req.kind;
  o.deg_u = o.deg_v = -1;
  o.accept_poor_fit = true;  // a comparison: the gate judges the main model only
  o.progress = nullptr;
  o.jobs = 1;
  try {
    FitContext ctx(data_, o);
    // Only what the report takes from a baseline (its figures and its model).
    if (req.kind == ModelKind::Dumay)
      ctx.finish(ctx.dumay_from_m1(m1, views, frame1), req.kind, sid_main, &out.result, nullptr,
                 nullptr, true);
    else
      ctx.finish(m1, req.kind, sid_main, &out.result, m1_cams, nullptr, true);
    out.ran = true;
  } catch (const std::exception& e) {
    out.error = e.what();
  }
  out.result.seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return out;
}

}  // namespace carm::fit
