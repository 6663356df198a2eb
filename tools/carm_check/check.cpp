#include "check.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "util/decimals.hpp"  // decimals

namespace carm::fit {

namespace {


std::string view_name(const DatasetView& v, std::size_t i) {
  std::ostringstream os;
  os << "view " << i << " (alpha " << v.alpha_deg << ", beta " << v.beta_deg << ", SID "
     << v.sid_mm << ")";
  return os.str();
}

// Raises `r`'s verdict when `value` exceeds a finite limit.
void judge(CheckResult* r, double value, double warn, double fail, const std::string& what,
           const std::string& unit) {
  auto raise = [&](Verdict v, double limit, const char* option) {
    if (static_cast<int>(v) <= static_cast<int>(r->verdict)) return;
    r->verdict = v;
    r->verdict_reason =
        what + " " + decimals(value, 3) + " " + unit + " > " + option + " " + decimals(limit, 3);
  };
  if (std::isfinite(fail) && value > fail) raise(Verdict::Fail, fail, unit == "px" ? "--fail-px" : "--fail-mm");
  if (std::isfinite(warn) && value > warn) raise(Verdict::Warn, warn, unit == "px" ? "--warn-px" : "--warn-mm");
}

}  // namespace

const char* verdict_name(Verdict v) {
  switch (v) {
    case Verdict::Pass: return "pass";
    case Verdict::Warn: return "warn";
    case Verdict::Fail: return "fail";
  }
  return "?";
}

void CheckThresholds::validate() const {
  auto pair = [](double warn, double fail, const std::string& unit, bool optional) {
    for (const auto& [v, name] : {std::pair{warn, "--warn-" + unit}, std::pair{fail, "--fail-" + unit}})
      if ((!optional || std::isfinite(v)) && !(v > 0))
        throw std::invalid_argument(name + ": must be a positive number of " + unit);
    if (std::isfinite(warn) && std::isfinite(fail) && warn > fail)
      throw std::invalid_argument("--warn-" + unit + " " + decimals(warn, 3) + " is above --fail-" +
                                  unit + " " + decimals(fail, 3) +
                                  "; the warn limit must be the lower one");
  };
  pair(warn_px, fail_px, "px", false);
  pair(warn_mm, fail_mm, "mm", true);
}

CheckResult run_check(const ModelFile& model, const Dataset& data, const CheckThresholds& limits,
                      std::size_t min_points) {
  CheckResult res;
  res.isocentre = model.isocentre();
  std::vector<PoseView> pose_views;
  std::vector<ViewGeometry> geometry;
  for (std::size_t i = 0; i < data.views.size(); ++i) {
    const DatasetView& v = data.views[i];
    if (v.setup == Setup::PlateOnDetector) {
      res.notes.push_back(view_name(v, i) + " is a plate-on-detector view: left out (the plate "
                                            "moves with the detector, not with the board)");
      continue;
    }
    if (v.points.size() < min_points) {
      res.notes.push_back(view_name(v, i) + " has " + std::to_string(v.points.size()) +
                          " points, fewer than " + std::to_string(min_points) + ": left out");
      continue;
    }
    ViewGeometry g;
    const carm_status st = model.view(v.alpha_deg, v.beta_deg, v.sid_mm, &g);
    if (st != CARM_OK)
      throw CheckInputError(view_name(v, i) + ": the model " + model.path() +
                            " cannot answer there (" + carm_status_name(st) +
                            "); check views must lie where the model is valid (carm-query)");
    PoseView pv;
    pv.P = g.P;
    pv.K = g.K;
    pv.R = g.R;
    pv.t = g.t;
    for (const ImagePoint& p : v.points) {
      const auto X = data.phantom.find(p.id);
      if (X == data.phantom.end())
        throw CheckInputError(view_name(v, i) + ": point id " + std::to_string(p.id) +
                              " is not on the phantom");
      pv.board_mm.push_back(X->second);
      pv.uv.emplace_back(p.u, p.v);
    }
    ViewCheck vc;
    vc.index = i;
    vc.alpha_deg = v.alpha_deg;
    vc.beta_deg = v.beta_deg;
    vc.sid_mm = v.sid_mm;
    vc.outside_domain = (g.flags & CARM_FLAG_OUTSIDE_DOMAIN) != 0;
    if (vc.outside_domain)
      res.notes.push_back(view_name(v, i) + " lies outside the model's calibrated domain: "
                                            "the model extrapolates there");
    res.views.push_back(vc);
    pose_views.push_back(std::move(pv));
    geometry.push_back(g);
  }
  if (pose_views.empty())
    throw CheckInputError((data.path.empty() ? std::string("the input") : data.path) +
                          ": no view to check (each needs " + std::to_string(min_points) +
                          " points or more, taken with the board fixed)");
  if (pose_views.size() == 1)
    res.notes.push_back("one view only: its board pose absorbs much of any model error; "
                        "check with 3 views or more at different orientations");
  try {
    res.board = fit_board_pose(pose_views);
  } catch (const BoardPoseError& e) {
    throw CheckInputError(e.what());
  }

  double sum = 0, sum2 = 0, sum2_mm = 0;
  for (std::size_t j = 0; j < pose_views.size(); ++j) {
    ViewCheck& vc = res.views[j];
    vc.residuals = pose_residuals(pose_views[j], res.board.pose);
    vc.n_points = vc.residuals.size();
    vc.mm_per_px = px_to_iso_mm(1.0, geometry[j], res.isocentre);
    double s = 0, s2 = 0;
    for (const Eigen::Vector2d& r : vc.residuals) {
      const double e = r.norm();  // NaN (behind the source) propagates: never a pass
      s += e;
      s2 += e * e;
      vc.max_px = std::max(vc.max_px, e);
      if (!std::isfinite(e)) vc.max_px = e;
    }
    vc.mean_px = s / vc.n_points;
    vc.rms_px = std::sqrt(s2 / vc.n_points);
    vc.rms_mm = vc.rms_px * vc.mm_per_px;
    sum += s;
    sum2 += s2;
    sum2_mm += s2 * vc.mm_per_px * vc.mm_per_px;
    res.n_points += vc.n_points;
    res.max_px = std::max(res.max_px, vc.max_px);
    res.worst_view_rms_px = std::max(res.worst_view_rms_px, vc.rms_px);
    res.worst_view_rms_mm = std::max(res.worst_view_rms_mm, vc.rms_mm);
    if (!std::isfinite(vc.rms_px)) res.worst_view_rms_px = res.worst_view_rms_mm = vc.rms_px;
  }
  res.mean_px = sum / res.n_points;
  res.rms_px = std::sqrt(sum2 / res.n_points);
  res.rms_mm = std::sqrt(sum2_mm / res.n_points);

  if (!std::isfinite(res.worst_view_rms_px)) {
    res.verdict = Verdict::Fail;
    res.verdict_reason = "a board point falls behind the model's source at the fitted pose";
  } else {
    judge(&res, res.worst_view_rms_px, limits.warn_px, limits.fail_px, "worst view rms", "px");
    judge(&res, res.worst_view_rms_mm, limits.warn_mm, limits.fail_mm,
          "worst view rms at the isocentre", "mm");
    if (res.verdict == Verdict::Pass)
      res.verdict_reason = "worst view rms " + decimals(res.worst_view_rms_px, 3) +
                           " px <= --warn-px " + decimals(limits.warn_px, 3);
  }
  return res;
}

}  // namespace carm::fit
