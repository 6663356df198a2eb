// carm-check's resolution from 3 views (alpha, beta = (-30, 0), (0, 20), (30, -20) at SID
// 1000 mm, the default simulated C-arm with a flat principal point, 0.1 px noise): for each
// model error, the mean rms over 20 noise seeds against the exact model's (the baseline, in
// the same run), the shift, the shift predicted from the noise-free effect (in quadrature
// with the noise) and the shift in units of the baseline's spread over the seeds.
#include "check.hpp"
#include "sim_model.hpp"

#include <cmath>
#include <cstdio>
#include <filesystem>

using namespace carm::fit;

int main() {
  const SimCarm carm = test::flat_carm();
  const std::string dir = std::filesystem::temp_directory_path().string();
  const ModelFile exact(test::write_model(test::exact_model(carm), dir + "/bench_check_exact.carm"));
  struct Case {
    const char* name;
    void (*apply)(Model*);
  } cases[] = {
      {"alpha axis 0.5 mm sideways (p.x)", [](Model* m) { m->kin.p.x() += 0.5; }},
      {"alpha axis 0.25 mm sideways", [](Model* m) { m->kin.p.x() += 0.25; }},
      {"alpha axis 0.5 mm along the beam (p.z)", [](Model* m) { m->kin.p.z() += 0.5; }},
      {"source circle radius r +0.5 mm", [](Model* m) { m->kin.r += 0.5; }},
      {"SID offset delta +0.5 mm", [](Model* m) { m->delta_mm += 0.5; }},
  };
  const int n = 20;
  std::vector<Dataset> data;
  for (int seed = 1; seed <= n; ++seed) data.push_back(test::check_views(carm, 0.1, seed));
  const Dataset clean = test::check_views(carm, 0.0, 1);
  double s = 0, s2 = 0;
  for (const Dataset& d : data) {
    const double r = run_check(exact, d, CheckThresholds{}).rms_px;
    s += r;
    s2 += r * r;
  }
  const double base = s / n, sd = std::sqrt(std::max(0.0, s2 / n - base * base));
  std::printf("baseline (exact model): rms %.4f px, sd over %d seeds %.5f px\n", base, n, sd);
  std::printf("%-40s %9s %9s %9s %9s %8s %10s\n", "model error", "rms px", "shift px",
              "pred px", "mm@iso", "shift/sd", "shift/pred");
  for (const Case& c : cases) {
    Model m = test::exact_model(carm);
    c.apply(&m);
    const ModelFile off(test::write_model(m, dir + "/bench_check_off.carm"));
    const double effect = test::predicted_check_rms(m, carm, clean);
    double t = 0, mm = 0;
    for (const Dataset& d : data) {
      const CheckResult r = run_check(off, d, CheckThresholds{});
      t += r.rms_px;
      mm += r.rms_mm;
    }
    const double mean = t / n, shift = mean - base;
    const double predicted = std::sqrt(base * base + effect * effect) - base;
    std::printf("%-40s %9.4f %9.4f %9.4f %9.4f %8.1f %10.3f\n", c.name, mean, shift, predicted,
                mm / n, shift / sd, shift / predicted);
  }
  return 0;
}
