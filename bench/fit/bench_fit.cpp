// carm-bench-fit: end-to-end figures of calibrate() on simulated C-arms.
//   speed     the M1 fit of the paper's 56-view set, init included, against OpenCV's
//             calibrateCamera on the same points in the same run (median of N runs)
//   accuracy  M1 / M2 / M3 / Dumay / per-view error against truth at the calibrated views,
//             held-out orientations (M2, M3, Dumay) and a held-out SID (M3)
//   seeds     20 seeded random C-arms (every 5th with the 90 degree detector roll): how many
//             converge to the M1 target
//   outliers  2 % gross outliers: accuracy and how many of them were rejected
// Usage: carm-bench-fit [--runs N] [--seeds N]
#include "calib/calibrate.hpp"
#include "sim/sim.hpp"
#include "truth/truth.hpp"

#include <opencv2/calib3d.hpp>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <set>
#include <string>
#include <vector>

using namespace carm::fit;

namespace {

constexpr double kM1TargetPx = 0.02;  // issue: M1, 0.1 px noise, mean vs truth

double now_s() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

std::vector<Vec3> lattice_of(const SimCarm& carm, const Dataset& d) {
  std::vector<Ray> rays;
  for (const DatasetView& v : d.views)
    if (v.setup == Setup::Motion) rays.push_back(central_ray(carm.P(v.alpha_deg, v.beta_deg, v.sid_mm)));
  return lattice_around(rays_centre(rays));
}

TruthSummary error_at(const Model& m, const SimCarm& carm, const std::vector<ViewKey>& at,
                      const std::vector<Vec3>& lattice) {
  return model_truth_error(m, at, [&carm](double a, double b, double s) { return carm.P(a, b, s); },
                           lattice);
}

std::vector<ViewKey> keys(const std::vector<Orientation>& o, double sid) {
  std::vector<ViewKey> k;
  for (const Orientation& x : o) k.push_back({x.alpha_deg, x.beta_deg, sid});
  return k;
}

// LM iterations of the model's own stages ("m1", "m1.stage1", ...); the log also holds the
// per-view fits that the axis check runs after the model fit.
int iterations(const FitResult& r, const std::string& model) {
  int n = 0;
  for (const IterationLog& it : r.log)
    if (it.stage == model || it.stage.rfind(model + ".", 0) == 0) ++n;
  return n;
}

void speed(int runs) {
  const SimCarm carm = default_carm();
  SimOptions so;
  const Dataset d = simulate(carm, so);
  std::size_t n_pts = 0;
  for (const DatasetView& v : d.views) n_pts += v.points.size();

  FitOptions fo;
  fo.kind = ModelKind::M1;
  std::vector<double> t_fit, t_cv;
  FitResult r;
  for (int i = 0; i < runs; ++i) {
    const double t0 = now_s();
    r = calibrate(d, fo);
    t_fit.push_back(now_s() - t0);
  }

  // OpenCV on the same points: one K (fx = fy, no distortion) + 6 dof per view.
  std::vector<std::vector<cv::Point3f>> obj;
  std::vector<std::vector<cv::Point2f>> img;
  for (const DatasetView& v : d.views) {
    obj.emplace_back();
    img.emplace_back();
    for (const ImagePoint& p : v.points) {
      const Vec3& X = d.phantom.at(p.id);
      obj.back().emplace_back(float(X.x()), float(X.y()), float(X.z()));
      img.back().emplace_back(float(p.u), float(p.v));
    }
  }
  const int flags = cv::CALIB_FIX_ASPECT_RATIO | cv::CALIB_ZERO_TANGENT_DIST | cv::CALIB_FIX_K1 |
                    cv::CALIB_FIX_K2 | cv::CALIB_FIX_K3;
  double cv_rms = 0;
  for (int i = 0; i < runs; ++i) {
    cv::Mat K = cv::Mat::eye(3, 3, CV_64F), dist = cv::Mat::zeros(5, 1, CV_64F);
    std::vector<cv::Mat> rv, tv;
    const double t0 = now_s();
    cv_rms = cv::calibrateCamera(obj, img, cv::Size(d.width, d.height), K, dist, rv, tv, flags);
    t_cv.push_back(now_s() - t0);
  }
  const double tf = median(t_fit), tc = median(t_cv);
  std::printf("== speed: M1, %zu views, %zu points, init to end, median of %d runs\n",
              d.views.size(), n_pts, runs);
  const int it = iterations(r, "m1");
  std::printf("carm M1 fit            %8.3f s  %3d m1 iterations (%zu log entries in all)  %7.2f ms per m1 iteration (wall / iterations)  rms %.4f px  %d params\n",
              tf, it, r.log.size(), 1e3 * tf / std::max(1, it), r.rms_px, r.n_params);
  std::printf("carm M1 fit (engine's own FitResult::seconds) %8.3f s\n", r.seconds);
  std::printf("OpenCV calibrateCamera %8.3f s  (one K, 6 dof per view)           rms %.4f px  %zu params\n",
              tc, cv_rms, 3 + 6 * d.views.size());
  std::printf("ratio carm / OpenCV    %8.3f\n\n", tf / tc);
}

void row(const char* model, const char* where, const TruthSummary& s) {
  std::printf("%-9s %-40s %4zu views  mean %8.4f px  worst view %8.4f px  max %8.4f px\n", model,
              where, s.views.size(), s.mean_px, s.worst_view_mean_px, s.max_px);
}

void accuracy() {
  std::printf("== accuracy vs truth: default C-arm, paper grid, 0.1 px noise; lattice 5x5x5 "
              "+-100 mm at the isocentre\n");
  const SimCarm carm = default_carm();
  const double sid = 1000.0;
  SimOptions so;
  so.sids = {sid};
  const Dataset d1 = simulate(carm, so);
  const std::vector<Vec3> lat = lattice_of(carm, d1);
  const std::vector<ViewKey> cal = keys(paper_grid(), sid), held = keys(paper_holdout_grid(), sid);

  for (ModelKind k : {ModelKind::M1, ModelKind::M2, ModelKind::Dumay, ModelKind::PerView}) {
    FitOptions fo;
    fo.kind = k;
    try {
      const FitResult r = calibrate(d1, fo);
      row(model_kind_name(k), "calibrated views, SID 1000", error_at(r.model, carm, cal, lat));
      if (k == ModelKind::M2 || k == ModelKind::Dumay)
        row(model_kind_name(k), "held-out orientations (paper 4.2), SID 1000",
            error_at(r.model, carm, held, lat));
    } catch (const std::exception& e) {
      std::printf("%-9s FAILED: %s\n", model_kind_name(k), e.what());
    }
  }

  SimOptions s3;
  s3.sids = {1000.0, 1150.0};
  s3.plate_series = true;
  const Dataset d3 = simulate(carm, s3);
  FitOptions fo;
  fo.kind = ModelKind::M3;
  try {
    const FitResult r = calibrate(d3, fo);
    std::vector<ViewKey> cal3 = keys(paper_grid(), 1000.0), c2 = keys(paper_grid(), 1150.0);
    cal3.insert(cal3.end(), c2.begin(), c2.end());
    row("m3", "calibrated views, SID 1000 + 1150", error_at(r.model, carm, cal3, lat));
    row("m3", "held-out SID 1075, paper grid", error_at(r.model, carm, keys(paper_grid(), 1075.0), lat));
    row("m3", "held-out SID 1075, held-out orientations", error_at(r.model, carm, keys(paper_holdout_grid(), 1075.0), lat));
    row("m3", "held-out SID 900 (outside), paper grid", error_at(r.model, carm, keys(paper_grid(), 900.0), lat));
  } catch (const std::exception& e) {
    std::printf("m3        FAILED: %s\n", e.what());
  }

  // The paper's own M3 design: motion views at one SID, k and delta from the plate series.
  SimOptions s1;
  s1.sids = {1000.0};
  s1.plate_series = true;
  try {
    const FitResult r = calibrate(simulate(carm, s1), fo);
    row("m3-plate", "one SID + plate: calibrated views, SID 1000", error_at(r.model, carm, cal, lat));
    row("m3-plate", "one SID + plate: held-out SID 1100", error_at(r.model, carm, keys(paper_grid(), 1100.0), lat));
    std::printf("m3-plate  k %.6f px/mm (true %.6f), delta %.3f mm (true %.3f)\n", r.model.k_px_per_mm,
                carm.k_px_per_mm(), r.model.delta_mm, carm.delta_mm);
  } catch (const std::exception& e) {
    std::printf("m3-plate  FAILED: %s\n", e.what());
  }
  std::printf("\n");
}

void seeds(int n) {
  std::printf("== convergence: %d random C-arms (seeds 1..%d, every 5th rolled 90 deg), M1, 0.1 px\n", n, n);
  int ok = 0, failed = 0;
  double worst = 0;
  const double t0 = now_s();
  for (int s = 1; s <= n; ++s) {
    RandomCarmOptions ro;
    ro.roll90 = (s % 5 == 0);
    const SimCarm carm = random_carm(static_cast<std::uint64_t>(s), ro);
    SimOptions so;
    so.seed = 1000 + s;
    const Dataset d = simulate(carm, so);
    FitOptions fo;
    fo.kind = ModelKind::M1;
    try {
      const FitResult r = calibrate(d, fo);
      std::vector<ViewKey> cal;
      for (const DatasetView& v : d.views) cal.push_back({v.alpha_deg, v.beta_deg, v.sid_mm});
      const double e = error_at(r.model, carm, cal, lattice_of(carm, d)).mean_px;
      worst = std::max(worst, e);
      const bool good = e <= kM1TargetPx;
      ok += good;
      if (!good) std::printf("  seed %2d%s: mean vs truth %.4f px (rms %.4f px)\n", s, ro.roll90 ? " roll90" : "", e, r.rms_px);
    } catch (const std::exception& e) {
      ++failed;
      std::printf("  seed %2d%s: FAILED: %s\n", s, ro.roll90 ? " roll90" : "", e.what());
    }
  }
  std::printf("converged to <= %.2f px mean vs truth: %d / %d (%d threw), worst mean %.4f px, %.1f s\n\n",
              kM1TargetPx, ok, n, failed, worst, now_s() - t0);
}

void outliers() {
  std::printf("== outliers: default C-arm, 2%% gross outliers (5-20 px), M1\n");
  const SimCarm carm = default_carm();
  SimOptions so;
  so.outlier_fraction = 0.02;
  SimTruth truth;
  const Dataset d = simulate(carm, so, &truth);
  std::set<std::pair<int, int>> bad;
  for (std::size_t j = 0; j < truth.views.size(); ++j)
    for (int id : truth.views[j].outlier_ids) bad.insert({static_cast<int>(j), id});
  FitOptions fo;
  fo.kind = ModelKind::M1;
  try {
    const FitResult r = calibrate(d, fo);
    int hit = 0;
    for (const Rejection& x : r.rejected) hit += bad.count({x.dataset_index, x.point_id});
    std::vector<ViewKey> cal;
    for (const DatasetView& v : d.views) cal.push_back({v.alpha_deg, v.beta_deg, v.sid_mm});
    row("m1", "calibrated views, 2% outliers", error_at(r.model, carm, cal, lattice_of(carm, d)));
    std::printf("outliers %zu, rejected %zu, of which true outliers %d (recall %.1f %%, false %zu)\n\n",
                bad.size(), r.rejected.size(), hit, 100.0 * hit / std::max<std::size_t>(1, bad.size()),
                r.rejected.size() - hit);
  } catch (const std::exception& e) {
    std::printf("m1 with outliers FAILED: %s\n\n", e.what());
  }
}

}  // namespace

int main(int argc, char** argv) {
  int runs = 5, n_seeds = 20;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--runs") && i + 1 < argc) runs = std::atoi(argv[++i]);
    else if (!std::strcmp(argv[i], "--seeds") && i + 1 < argc) n_seeds = std::atoi(argv[++i]);
    else {
      std::fprintf(stderr, "usage: carm-bench-fit [--runs N] [--seeds N]\n");
      return 2;
    }
  }
  speed(std::max(1, runs));
  accuracy();
  seeds(std::max(1, n_seeds));
  outliers();
  return 0;
}
