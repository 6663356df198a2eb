// The parts of carm-fit that need no fit: the argument parser, the dataset input and the
// report writer (the truth module's own tests are in tests/truth).
#include "args.hpp"
#include "dataset_input.hpp"
#include "report.hpp"
#include "sim/sim.hpp"
#include "truth/truth.hpp"

#include <cjson/cJSON.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>

namespace carm::fit {
namespace {

// ---- arguments -------------------------------------------------------------------------

TEST(Args, AcceptPoorFitAndTheGatesExitCode) {
  EXPECT_FALSE(parse_args({"d.json", "-o", "m.carm"}).accept_poor_fit);
  EXPECT_TRUE(parse_args({"d.json", "-o", "m.carm", "--accept-poor-fit"}).accept_poor_fit);
  EXPECT_EQ(kExitQualityGate, 4);
  const std::string u = usage_text();
  EXPECT_NE(u.find("--accept-poor-fit"), std::string::npos);
  EXPECT_NE(u.find("  4  the fit ran but the quality gate refused it"), std::string::npos);
  EXPECT_NE(u.find("degrees 0..6"), std::string::npos);
  EXPECT_THROW(parse_args({"d.json", "-o", "m.carm", "--deg", "7,1"}), UsageError);
}

TEST(Args, FullCommandLine) {
  const CliOptions o = parse_args({"d.json", "-o", "out/m.carm", "--model", "m2", "--deg", "2,3",
                                   "--seed", "42", "--quiet", "--truth", "t.json"});
  EXPECT_EQ(o.dataset, "d.json");
  EXPECT_EQ(o.output, "out/m.carm");
  EXPECT_EQ(o.report, "out/m.report.json");
  EXPECT_EQ(json_path_for(o.output), "out/m.json");
  ASSERT_TRUE(o.kind.has_value());
  EXPECT_EQ(*o.kind, ModelKind::M2);
  EXPECT_EQ(o.deg_u, 2);
  EXPECT_EQ(o.deg_v, 3);
  EXPECT_EQ(o.seed, 42u);
  EXPECT_TRUE(o.quiet);
  EXPECT_EQ(o.truth, "t.json");
  EXPECT_FALSE(parse_args({"d.json", "-o", "m.carm"}).kind.has_value());
  EXPECT_EQ(parse_args({"d.json", "-o", "m.carm", "--model", "per-view"}).kind, ModelKind::PerView);
  EXPECT_TRUE(parse_args({"--help"}).help);
}

TEST(Args, UsageErrors) {
  using V = std::vector<std::string>;
  for (const V& bad : {V{}, V{"d.json"}, V{"d.json", "-o"}, V{"d.json", "-o", "m.bin"},
                       V{"d.json", "-o", "m.carm", "--model", "m4"},
                       V{"d.json", "-o", "m.carm", "--deg", "2"},
                       V{"d.json", "-o", "m.carm", "--deg", "2,9"},
                       V{"d.json", "-o", "m.carm", "--seed", "-1"},
                       V{"d.json", "-o", "m.carm", "--seed", "x"},
                       V{"d.json", "-o", "m.carm", "--frobnicate"},
                       V{"d.json", "e.json", "-o", "m.carm"},
                       V{"d.json", "-o", "m.carm", "--report", "m.json"},
                       V{"d.json", "-o", "m.carm", "--model", "m1", "--deg", "1,1"},
                       V{"d.json", "-o", "m.carm", "--flex-basis", "spline"},
                       V{"d.json", "-o", "m.carm", "--flex-basis", "gravity", "--flex-basis", "x"},
                       V{"d.json", "-o", "m.carm", "--model", "m3", "--flex-basis", "poly"},
                       V{"d.json", "-o", "m.carm", "--no-flex", "--flex-basis", "poly"},
                       V{"d.json", "-o", "m.carm", "--model", "flex", "--no-flex"}})
    EXPECT_THROW(parse_args(bad), UsageError) << ::testing::PrintToString(bad);
}

TEST(Args, FlexOptions) {
  const CliOptions d = parse_args({"d.json", "-o", "m.carm"});
  EXPECT_TRUE(d.flex_auto);
  EXPECT_FALSE(d.flex_basis.has_value());
  EXPECT_FALSE(parse_args({"d.json", "-o", "m.carm", "--no-flex"}).flex_auto);
  const CliOptions f = parse_args({"d.json", "-o", "m.carm", "--model", "flex", "--flex-basis",
                                   "gravity"});
  EXPECT_EQ(f.kind, ModelKind::Flex);
  EXPECT_EQ(f.flex_basis, FlexBasisKind::Gravity);
  EXPECT_EQ(parse_args({"d.json", "-o", "m.carm", "--flex-basis", "poly"}).flex_basis,
            FlexBasisKind::Poly);
  try {
    parse_args({"d.json", "-o", "m.carm", "--flex-basis", "spline"});
    ADD_FAILURE() << "--flex-basis spline was accepted";
  } catch (const UsageError& e) {
    EXPECT_NE(std::string(e.what()).find("--flex-basis expects gravity or poly"), std::string::npos)
        << e.what();
  }
}

// ---- dataset input: read, hashed and parsed once ---------------------------------------

std::string unit_temp_dir(const std::string& name) {
  const std::filesystem::path dir = std::filesystem::path(::testing::TempDir()) /
                                    ("carm_fit_unit_" + std::to_string(::getpid()) + "_" + name);
  std::filesystem::create_directories(dir);
  return dir.string();
}

void write_text(const std::string& path, const std::string& text) {
  std::ofstream f(path, std::ios::binary);
  f << text;
}

TEST(DatasetInput, PointsDatasetIsParsedOnceAndHashedFromItsBytes) {
  const std::string dir = unit_temp_dir("points");
  const std::string path = dir + "/dataset.json";
  SimOptions opt;
  opt.orientations = {{0, 0}, {20, 0}, {0, 20}, {-20, 10}};
  write_dataset(simulate(default_carm(), opt), path);

  const DatasetInput in = read_dataset_input(path);
  EXPECT_TRUE(in.image_views.empty());
  EXPECT_EQ(in.file_digest, sha256_file(path));
  ASSERT_TRUE(in.json);
  const Dataset from_tree = dataset_from_json(*in.json, path);
  const Dataset from_file = read_dataset(path);
  EXPECT_EQ(dataset_to_json(from_tree, path), dataset_to_json(from_file, path));
  EXPECT_EQ(from_tree.warnings, from_file.warnings);
  EXPECT_EQ(from_tree.path, path);
  std::filesystem::remove_all(dir);
}

TEST(DatasetInput, ImageOnlyViewsAreFoundInTheSameParse) {
  const std::string dir = unit_temp_dir("images");
  write_text(dir + "/a.png", "not decoded here");
  std::filesystem::create_directories(dir + "/sub");
  write_text(dir + "/sub/b.png", "nor this");
  const std::string head =
      R"({"format": "carm-dataset", "version": 1, "image": {"width": 64, "height": 64},
          "phantom": {"points": [[0, 0, 0, 0]]}, "views": [)";
  const std::string path = dir + "/images.json";
  const std::string text = head +
                           R"({"alpha_deg": 10, "beta_deg": -5, "sid_mm": 1000, "image": "a.png"},
                              {"alpha_deg": 20, "image": "sub/b.png", "points": []}]})";
  write_text(path, text);
  const DatasetInput in = read_dataset_input(path);
  ASSERT_EQ(in.image_views.size(), 2u);
  EXPECT_EQ(in.image_views[0].file, dir + "/a.png");
  EXPECT_EQ(in.image_views[1].file, dir + "/sub/b.png");
  EXPECT_EQ(in.image_views[0].alpha_deg, 10);
  EXPECT_EQ(in.image_views[0].beta_deg, -5);
  EXPECT_EQ(in.image_views[0].sid_mm, 1000);
  EXPECT_EQ(in.image_views[1].alpha_deg, 20);
  EXPECT_TRUE(std::isnan(in.image_views[1].beta_deg));  // not given: from the DICOM tags
  EXPECT_TRUE(std::isnan(in.image_views[1].sid_mm));
  EXPECT_EQ(in.file_digest, sha256(text.data(), text.size()));

  // One view with points: not image input; the tree goes to dataset_from_json as it is.
  const std::string mixed = dir + "/mixed.json";
  write_text(mixed, head + R"({"image": "a.png"}, {"image": "a.png", "points": [[0, 1, 1]]}]})");
  EXPECT_TRUE(read_dataset_input(mixed).image_views.empty());

  // A view image that is not there: the error names the dataset and the image.
  const std::string missing = dir + "/missing.json";
  write_text(missing, head + R"({"image": "a.png"}, {"image": "gone.png"}]})");
  try {
    read_dataset_input(missing);
    ADD_FAILURE() << "no error for a missing view image";
  } catch (const DatasetError& e) {
    EXPECT_NE(std::string(e.what()).find(missing), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("gone.png does not exist"), std::string::npos) << e.what();
  }
  std::filesystem::remove_all(dir);
}

TEST(DatasetInput, UnreadableOrMalformedFilesGiveReadDatasetsMessages) {
  const std::string dir = unit_temp_dir("bad");
  const std::string bad = dir + "/bad.json";
  write_text(bad, "{\n  \"format\": \"carm-dataset\",\n  oops\n}\n");
  const std::string absent = dir + "/absent.json";
  for (const std::string& path : {bad, absent}) {
    std::string expected, got;
    try {
      read_dataset(path);
    } catch (const DatasetError& e) {
      expected = e.what();
    }
    try {
      read_dataset_input(path);
    } catch (const DatasetError& e) {
      got = e.what();
    }
    EXPECT_FALSE(expected.empty());
    EXPECT_EQ(got, expected);
  }
  std::filesystem::remove_all(dir);
}

// ---- report ----------------------------------------------------------------------------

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
