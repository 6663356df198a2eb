// The fit report's JSON (fit_report_json.hpp) on hand-built results: every field of the
// fit and its context, the null for an unknown figure, the flex terms as a block.
#include "plot/fit_report_json.hpp"

#include <cjson/cJSON.h>
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <string>

namespace carm::fit {
namespace {
TEST(Report, HoldsEveryFieldOfTheFit) {
  FitResult r;
  r.model.kind = ModelKind::M2;
  r.rms_px = 0.11;
  r.mean_px = 0.09;
  r.max_px = 0.5;
  r.n_points = 1300;
  r.n_params = 29;
  r.views = {{0, -30, -45, 1000, 650, 1, 0.08, 0.4}, {1, -30, -30, 1000, 650, 0, 0.1, 0.5}};
  r.log = {{"m1", 0, 10.0, 2.0, 1e-3, 0.0}, {"m1", 1, 1.0, 0.1, 1e-4, 0.2}};
  r.params = {{"r", 780.5, 0.2, false, ""}, {"E0.rx", 0.0, 0.0, true, "beta constant"}};
  r.rejected = {{0, 123, 14.5}};
  r.axis_check = {{0, -30, -45, 0.01, 0.02, 0.03, 0.04}, {1, 0, 10, 0, 0.01, -1, 0.02}};
  r.cv = {{2, 2, 0.12, 0.15}};
  r.uncertainty = {{0, 0, 1000, true, 0.01, 0.03}};
  r.notes = {"chose M2: one SID, 56 orientations"};
  r.seconds = 0.25;
  ReportContext ctx;
  ctx.dataset_path = "d.json";
  ctx.dataset_sha256_hex = std::string(64, 'a');
  ctx.seed = 9;
  Baseline dumay;
  dumay.name = "dumay";
  dumay.ran = true;
  dumay.mean_px = 3.5;
  Baseline pv;
  pv.name = "per_view";
  pv.error = "not enough points";
  ctx.baselines = {dumay, pv};
  TruthSummary ts;
  ts.views = {{-30, -45, 1000, 0.01, 0.02}};
  ts.mean_px = 0.01;
  ctx.truth = ts;
  ctx.truth_path = "t.json";
  ctx.total_seconds = std::numeric_limits<double>::quiet_NaN();

  const std::string text = report_json(r, ctx);
  cJSON* j = cJSON_Parse(text.c_str());
  ASSERT_NE(j, nullptr) << text;
  auto get = [](const cJSON* o, const char* k) { return cJSON_GetObjectItemCaseSensitive(o, k); };
  for (const char* k : {"rms_px", "mean_px", "max_px", "model", "views", "iterations",
                        "parameters", "rejected", "axis_check", "cross_validation",
                        "uncertainty", "notes", "seed", "dataset", "seconds", "baselines", "truth"})
    EXPECT_NE(get(j, k), nullptr) << k;
  EXPECT_STREQ(get(j, "model")->valuestring, "m2");
  EXPECT_DOUBLE_EQ(get(j, "rms_px")->valuedouble, 0.11);
  EXPECT_EQ(cJSON_GetArraySize(get(j, "views")), 2);
  const cJSON* v0 = cJSON_GetArrayItem(get(j, "views"), 0);
  EXPECT_DOUBLE_EQ(get(v0, "beta_deg")->valuedouble, -45);
  EXPECT_EQ(get(v0, "n_rejected")->valueint, 1);
  const cJSON* p1 = cJSON_GetArrayItem(get(j, "parameters"), 1);
  EXPECT_TRUE(cJSON_IsTrue(get(p1, "held")));
  EXPECT_STREQ(get(p1, "why")->valuestring, "beta constant");
  const cJSON* a1 = cJSON_GetArrayItem(get(j, "axis_check"), 1);
  EXPECT_TRUE(cJSON_IsNull(get(a1, "alpha_axis_err_deg")));  // angle 0: no axis
  EXPECT_DOUBLE_EQ(get(a1, "beta_axis_err_deg")->valuedouble, 0.02);
  EXPECT_EQ(get(j, "seed")->valueint, 9);
  EXPECT_STREQ(get(get(j, "dataset"), "sha256")->valuestring, ctx.dataset_sha256_hex.c_str());
  EXPECT_TRUE(cJSON_IsNull(get(j, "total_seconds")));  // NaN is written as null, not "nan"
  const cJSON* bl = get(j, "baselines");
  EXPECT_DOUBLE_EQ(get(get(bl, "dumay"), "mean_px")->valuedouble, 3.5);
  EXPECT_TRUE(cJSON_IsFalse(get(get(bl, "per_view"), "ran")));
  EXPECT_STREQ(get(get(bl, "per_view"), "error")->valuestring, "not enough points");
  EXPECT_EQ(cJSON_GetArraySize(get(get(j, "truth"), "views")), 1);
  cJSON_Delete(j);

  const std::string s = summary_text(r, ctx);
  EXPECT_NE(s.find("m2"), std::string::npos);
  EXPECT_NE(s.find("E0.rx"), std::string::npos);  // the held parameter is named
  EXPECT_NE(s.find("dumay"), std::string::npos);
  EXPECT_NE(s.find("38.9x"), std::string::npos) << s;  // 3.5 / 0.09
}

TEST(Report, FlexTermsAsAStructuredBlock) {
  FitResult r;
  r.model.kind = ModelKind::Flex;
  FlexTerms& fx = r.model.flex;
  fx.basis.kind = FlexBasisKind::Poly;
  fx.basis.order = 1;
  fx.basis.beta_c = -7.5;
  fx.coef[kFlexTX] = {0.0, 1.25, -0.5};  // 1, x, y
  fx.coef[kFlexSkew] = {0.1};
  r.params = {{"flex.t.x[1]", 0.0, 0.0, true, "a constant pose correction"},
              {"flex.t.x[x]", 1.25, 0.03, false, ""}};  // t.x[y], skew[1]: no rows
  r.flex_cv = {{"m3", 0, 0.5, 0.6, false}, {"poly degree 1", 4, 0.2, 0.25, true}};
  auto get = [](const cJSON* o, const char* k) { return cJSON_GetObjectItemCaseSensitive(o, k); };
  const std::string text = report_json(r, ReportContext{});
  cJSON* j = cJSON_Parse(text.c_str());
  ASSERT_NE(j, nullptr) << text;
  const cJSON* f = get(j, "flex");
  ASSERT_NE(f, nullptr) << text;
  EXPECT_STREQ(get(f, "basis")->valuestring, "poly");
  EXPECT_EQ(get(f, "order")->valueint, 1);
  EXPECT_DOUBLE_EQ(get(f, "beta_c")->valuedouble, -7.5);
  EXPECT_EQ(get(f, "gravity_ref"), nullptr);  // gravity only
  const cJSON* ch = get(f, "channels");
  ASSERT_EQ(cJSON_GetArraySize(ch), 2);  // only the channels the model has
  const cJSON* tx = cJSON_GetArrayItem(ch, 0);
  EXPECT_STREQ(get(tx, "channel")->valuestring, "t.x");
  EXPECT_STREQ(get(tx, "unit")->valuestring, "mm");
  const cJSON* terms = get(tx, "terms");
  ASSERT_EQ(cJSON_GetArraySize(terms), 3);
  const cJSON* t0 = cJSON_GetArrayItem(terms, 0);
  const cJSON* t1 = cJSON_GetArrayItem(terms, 1);
  const cJSON* t2 = cJSON_GetArrayItem(terms, 2);
  EXPECT_STREQ(get(t0, "term")->valuestring, "1");
  EXPECT_TRUE(cJSON_IsTrue(get(t0, "held")));
  EXPECT_STREQ(get(t0, "why")->valuestring, "a constant pose correction");
  EXPECT_STREQ(get(t1, "name")->valuestring, "flex.t.x[x]");
  EXPECT_DOUBLE_EQ(get(t1, "value")->valuedouble, 1.25);
  EXPECT_DOUBLE_EQ(get(t1, "sigma")->valuedouble, 0.03);
  EXPECT_TRUE(cJSON_IsFalse(get(t1, "held")));
  EXPECT_DOUBLE_EQ(get(t2, "value")->valuedouble, -0.5);
  EXPECT_TRUE(cJSON_IsNull(get(t2, "sigma")));  // no row in the parameter table
  EXPECT_TRUE(cJSON_IsNull(get(t2, "held")));
  EXPECT_STREQ(get(cJSON_GetArrayItem(ch, 1), "channel")->valuestring, "skew");
  const cJSON* cv = get(j, "flex_cross_validation");
  ASSERT_EQ(cJSON_GetArraySize(cv), 2);
  EXPECT_TRUE(cJSON_IsTrue(get(cJSON_GetArrayItem(cv, 1), "chosen")));
  cJSON_Delete(j);
  EXPECT_NE(summary_text(r, ReportContext{}).find("flex cv    m3 0.500, poly degree 1 0.200*"),
            std::string::npos);

  r.model.kind = ModelKind::M3;  // flex tried, the rigid model kept: no block
  cJSON* k = cJSON_Parse(report_json(r, ReportContext{}).c_str());
  EXPECT_EQ(get(k, "flex"), nullptr);
  cJSON_Delete(k);
}

}  // namespace
}  // namespace carm::fit
