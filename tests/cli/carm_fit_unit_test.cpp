// The parts of carm-fit that need no fit: the argument parser and the dataset input (the
// report's tests are in tests/plot, the truth module's in tests/truth).
#include "args.hpp"
#include "dataset_input.hpp"
#include "sim/sim.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>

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

}  // namespace
}  // namespace carm::fit
