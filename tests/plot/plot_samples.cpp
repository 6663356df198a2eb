#include "plot_samples.hpp"

#include <cmath>
#include <string>
#include <vector>

namespace carm::fit::test {

int count(const std::string& s, const std::string& what) {
  int n = 0;
  for (std::size_t p = s.find(what); p != std::string::npos; p = s.find(what, p + what.size())) ++n;
  return n;
}

const double kAlphas[7] = {-30, -20, -10, 0, 10, 20, 30};
const double kBetas[8] = {-45, -30, -20, -10, 0, 10, 20, 30};
// Li et al. 2008, Table 1 (unit: pixel).
const double kTable1Max[7][8] = {{1.17, 0.49, 0.08, 0.19, 0.27, 0.21, 0.36, 0.63},
                                 {1.45, 0.24, 0.50, 0.54, 0.44, 0.22, 0.19, 0.68},
                                 {0.85, 0.78, 1.04, 1.37, 0.89, 0.56, 0.25, 0.51},
                                 {0.69, 0.28, 1.26, 0.80, 0.85, 0.74, 0.50, 1.27},
                                 {1.73, 0.47, 0.27, 0.73, 0.99, 0.54, 0.23, 0.87},
                                 {1.68, 0.45, 0.22, 0.18, 0.41, 0.65, 0.20, 0.89},
                                 {1.30, 1.31, 0.66, 0.12, 0.22, 0.07, 0.33, 1.03}};
const double kTable1Mean[7][8] = {{0.16, 0.11, 0.01, 0.04, 0.05, 0.04, 0.06, 0.13},
                                  {0.33, 0.05, 0.08, 0.13, 0.12, 0.07, 0.03, 0.11},
                                  {0.22, 0.12, 0.24, 0.33, 0.30, 0.22, 0.07, 0.09},
                                  {0.16, 0.07, 0.27, 0.28, 0.34, 0.23, 0.13, 0.23},
                                  {0.35, 0.10, 0.07, 0.28, 0.35, 0.17, 0.05, 0.11},
                                  {0.20, 0.05, 0.04, 0.05, 0.14, 0.19, 0.03, 0.12},
                                  {0.63, 0.22, 0.10, 0.03, 0.06, 0.01, 0.05, 0.18}};
const char* const kTable1MaxText[7][8] = {
    {"1.17", "0.49", "0.08", "0.19", "0.27", "0.21", "0.36", "0.63"},
    {"1.45", "0.24", "0.50", "0.54", "0.44", "0.22", "0.19", "0.68"},
    {"0.85", "0.78", "1.04", "1.37", "0.89", "0.56", "0.25", "0.51"},
    {"0.69", "0.28", "1.26", "0.80", "0.85", "0.74", "0.50", "1.27"},
    {"1.73", "0.47", "0.27", "0.73", "0.99", "0.54", "0.23", "0.87"},
    {"1.68", "0.45", "0.22", "0.18", "0.41", "0.65", "0.20", "0.89"},
    {"1.30", "1.31", "0.66", "0.12", "0.22", "0.07", "0.33", "1.03"}};

bool held_out(int ia, int ib) { return (ia == 2 && ib == 5) || (ia == 5 && ib == 1); }

FitResult sample_fit() {
  FitResult f;
  f.model.kind = ModelKind::M2;
  f.model.u0_poly.degree = 2;
  f.model.v0_poly.degree = 3;
  f.rms_px = 0.31;
  f.mean_px = 0.15;
  f.max_px = 1.73;
  f.n_params = 129;
  f.seconds = 12.5;
  int index = 0;
  for (int ia = 0; ia < 7; ++ia)
    for (int ib = 0; ib < 8; ++ib, ++index) {
      if (held_out(ia, ib)) continue;
      ViewReport v;
      v.dataset_index = index;
      v.alpha_deg = kAlphas[ia];
      v.beta_deg = kBetas[ib];
      v.sid_mm = 900;
      v.n_points = 729;
      v.n_rejected = (ia + ib) % 13 == 5 ? 2 : 0;
      v.mean_px = kTable1Mean[ia][ib];
      v.max_px = kTable1Max[ia][ib];
      f.n_points += v.n_points - v.n_rejected;
      for (int k = 0; k < v.n_rejected; ++k) f.rejected.push_back({index, 100 + k, 9.5});
      f.views.push_back(v);

      AxisCheckRow a;
      a.dataset_index = index;
      a.alpha_deg = v.alpha_deg;
      a.beta_deg = v.beta_deg;
      a.alpha_angle_err_deg = 0.19 + 0.001 * (index % 40);
      a.beta_angle_err_deg = 0.23 - 0.001 * (index % 30);
      a.alpha_axis_err_deg = v.alpha_deg == 0 ? -1 : 0.02 + 0.0002 * (index % 10);
      a.beta_axis_err_deg = v.beta_deg == 0 ? -1 : 0.01 + 0.0002 * (index % 7);
      f.axis_check.push_back(a);
    }
  // Fig. 8's shape: a large first drop, then convergence.
  const struct {
    const char* stage;
    int n;
    double start;
  } stages[] = {{"m2.stage1", 4, 40.0}, {"m2", 11, 3.0}, {"m2.refit1", 3, 0.35}};
  for (const auto& s : stages)
    for (int i = 1; i <= s.n; ++i) {
      IterationLog it;
      it.stage = s.stage;
      it.iteration = i;
      it.rms_px = 0.3 + s.start * std::pow(0.3, i);
      it.cost = it.rms_px * it.rms_px * f.n_points;
      it.lambda = 1e-3 * std::pow(0.3, i);
      f.log.push_back(it);
    }
  for (int du = 0; du <= 4; ++du)
    for (int dv = 0; dv <= 4; ++dv) {
      CvRow r;
      r.deg_u = du;
      r.deg_v = dv;
      r.heldout_mean_px = 0.9 + 6.0 / (1 + du * du) + 4.0 / (1 + dv * dv) + 0.05 * du * dv;
      r.heldout_rms_px = 1.2 * r.heldout_mean_px;
      f.cv.push_back(r);
    }
  const double as[5] = {-45, -30, 0, 30, 45}, bs[5] = {-60, -45, -7.5, 30, 45};
  for (double a : as)
    for (double b : bs) {
      UncertaintyRow u;
      u.alpha_deg = a;
      u.beta_deg = b;
      u.sid_mm = 900;
      u.inside_domain = a >= -30 && a <= 30 && b >= -45 && b <= 30;
      u.rms_px = 0.05 + 0.0004 * (a * a + b * b) * (u.inside_domain ? 0.2 : 1.0);
      u.max_px = 1.5 * u.rms_px;
      f.uncertainty.push_back(u);
    }
  ParamReport held;
  held.name = "r";
  held.held = true;
  held.why = "beta never changes";
  f.params.push_back(held);
  f.notes.push_back("u0/v0 degrees (2, 3) chosen by cross-validation over 7 folds");
  f.notes.push_back("a long note that must wrap onto a second line because it is longer than "
                    "one hundred and twenty characters, which is the wrap width of the notes "
                    "section of the page");
  return f;
}

FitResult sample_fit_m1() {
  FitResult f = sample_fit();
  f.model.kind = ModelKind::M1;
  f.cv.clear();
  return f;
}

namespace {
std::vector<FlexCvRow> flex_cv_rows(int chosen) {
  const struct {
    const char* name;
    int n;
    double mean;
  } rows[] = {{"m2", 0, 0.50}, {"aspect+skew", 2, 0.49}, {"gravity order 1", 6, 0.12},
              {"gravity order 2", 14, 0.13}};
  std::vector<FlexCvRow> out;
  for (int i = 0; i < 4; ++i) {
    FlexCvRow r;
    r.candidate = rows[i].name;
    r.n_params = rows[i].n;
    r.heldout_mean_px = rows[i].mean;
    r.heldout_rms_px = 1.25 * rows[i].mean;
    r.chosen = i == chosen;
    out.push_back(r);
  }
  return out;
}
}  // namespace

FitResult sample_fit_flex() {
  FitResult f = sample_fit();
  f.model.kind = ModelKind::Flex;
  f.flex_cv = flex_cv_rows(2);
  f.model.domain.alpha_min_deg = -30;
  f.model.domain.alpha_max_deg = 30;
  f.model.domain.beta_min_deg = -45;
  f.model.domain.beta_max_deg = 30;
  FlexTerms& fx = f.model.flex;
  fx.basis.kind = FlexBasisKind::Gravity;
  fx.basis.order = 1;
  fx.coef[kFlexRotX] = {0.0, 2.5e-4, 1.0e-3, -7.0e-3};
  fx.coef[kFlexTY] = {0.0, 0.19, -0.26, -3.7};
  fx.coef[kFlexFocal] = {0.0, 0.0, 0.0, 0.0};
  const char* terms[4] = {"1", "gx", "gy", "gz"};
  for (int ch : {static_cast<int>(kFlexRotX), static_cast<int>(kFlexTY)})
    for (int j = 0; j < 4; ++j) {
      ParamReport p;
      p.name = std::string("flex.") + flex_channel_name(ch) + "[" + terms[j] + "]";
      p.value = fx.coef[ch][j];
      p.sigma = j == 0 ? 0 : 0.01 * std::fabs(p.value);
      p.held = j == 0;
      if (p.held) p.why = "a constant pose correction is the rigid chain's";
      f.params.push_back(p);
    }
  return f;
}

FitResult sample_fit_flex_rejected() {
  FitResult f = sample_fit();
  f.flex_cv = flex_cv_rows(0);
  return f;
}

}  // namespace carm::fit::test
