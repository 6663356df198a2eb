// carm-xray-sim's condition options through the command line: a changed pixel pitch keeps
// dataset, truth and image consistent with one another and with the plain pinhole relation
// (points scale about the principal point by the pitch ratio); --invert stores the exact
// complement; bad values are usage errors naming the option.

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cjson/cJSON.h>
#include <Eigen/Geometry>
#include <cstdlib>
#include <fstream>
#include <map>
#include <memory>
#include <opencv2/imgcodecs.hpp>
#include <sstream>
#include <string>

#include "board/board.hpp"
#include "dataset/dataset.hpp"

namespace carm::fit {
namespace {

std::string temp_dir(const std::string& tag) {
  return ::testing::TempDir() + "carm_xray_cli_" + tag + "_" + std::to_string(::getpid());
}

// Runs carm-xray-sim with `args`; returns its exit status, stderr in *err.
int run(const std::string& args, std::string* err = nullptr) {
  const std::string log = temp_dir("log") + ".txt";
  const std::string cmd = std::string(CARM_XRAY_SIM_EXE) + " " + args + " > /dev/null 2> " + log;
  const int st = std::system(cmd.c_str());
  std::ifstream f(log);
  std::stringstream ss;
  ss << f.rdbuf();
  if (err) *err = ss.str();
  std::remove(log.c_str());
  return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

using Json = std::unique_ptr<cJSON, decltype(&cJSON_Delete)>;
Json read_json(const std::string& path) {
  std::ifstream f(path);
  std::stringstream ss;
  ss << f.rdbuf();
  return Json(cJSON_Parse(ss.str().c_str()), &cJSON_Delete);
}

struct ViewTruth {
  Eigen::Matrix<double, 3, 4> P;
  double f, u0, v0;
};
std::vector<ViewTruth> truth_views(const cJSON* truth) {
  std::vector<ViewTruth> out;
  const cJSON* v;
  cJSON_ArrayForEach(v, cJSON_GetObjectItem(truth, "views")) {
    ViewTruth t;
    const cJSON* P = cJSON_GetObjectItem(v, "P");
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 4; ++j)
        t.P(i, j) = cJSON_GetArrayItem(cJSON_GetArrayItem(P, i), j)->valuedouble;
    t.f = cJSON_GetObjectItem(v, "f_px")->valuedouble;
    t.u0 = cJSON_GetObjectItem(v, "u0_px")->valuedouble;
    t.v0 = cJSON_GetObjectItem(v, "v0_px")->valuedouble;
    out.push_back(t);
  }
  return out;
}

// Darkness-weighted centroid (1 - I / background) under a Gaussian window of sigma 4 px
// centred at p: a cross whose arms run symmetrically through p has its centroid at p.
Eigen::Vector2d dark_centroid(const cv::Mat& img, const Eigen::Vector2d& p) {
  const int cu = int(std::lround(p.x())), cv_ = int(std::lround(p.y())), half = 16;
  double bg = 0;
  for (int v = cv_ - half; v <= cv_ + half; ++v)
    for (int u = cu - half; u <= cu + half; ++u) bg = std::max(bg, double(img.at<std::uint16_t>(v, u)));
  double s = 0, su = 0, sv = 0;
  for (int v = cv_ - half; v <= cv_ + half; ++v)
    for (int u = cu - half; u <= cu + half; ++u) {
      const double r2 = (u - p.x()) * (u - p.x()) + (v - p.y()) * (v - p.y());
      const double w = (1 - img.at<std::uint16_t>(v, u) / bg) * std::exp(-r2 / 32);
      s += w, su += w * u, sv += w * v;
    }
  return {su / s, sv / s};
}

TEST(XrayCli, PixelPitchKeepsPointsTruthAndImageConsistent) {
  const std::string a = temp_dir("p04"), b = temp_dir("p02");
  const std::string common = " --views 0:0,30:-30 --photons 0 --supersample 2";
  ASSERT_EQ(run("-o " + a + common), 0);
  ASSERT_EQ(run("-o " + b + common + " --pixel-mm 0.2"), 0);
  const Dataset da = read_dataset(a + "/dataset.json"), db = read_dataset(b + "/dataset.json");
  const Json ta = read_json(a + "/truth.json"), tb = read_json(b + "/truth.json");
  ASSERT_TRUE(ta && tb);
  EXPECT_EQ(db.pixel_spacing_mm, 0.2);
  EXPECT_EQ(db.width, 1024);  // the image size is kept
  const std::vector<ViewTruth> va = truth_views(ta.get()), vb = truth_views(tb.get());
  ASSERT_EQ(va.size(), 2u);
  ASSERT_EQ(vb.size(), 2u);
  int compared = 0, centroids = 0;
  for (size_t i = 0; i < 2; ++i) {
    // K follows the pitch: f doubles, the principal point (px) stays.
    EXPECT_NEAR(vb[i].f, 2 * va[i].f, 1e-9 * va[i].f);
    EXPECT_NEAR(vb[i].u0, va[i].u0, 1e-12);
    EXPECT_NEAR(vb[i].v0, va[i].v0, 1e-12);
    std::map<int, Eigen::Vector2d> pa;
    for (const ImagePoint& q : da.views[i].points) pa[q.id] = {q.u, q.v};
    const Eigen::Vector2d c(va[i].u0, va[i].v0);
    const cv::Mat img = cv::imread(b + "/" + db.views[i].image, cv::IMREAD_UNCHANGED);
    ASSERT_EQ(img.type(), CV_16U);
    for (const ImagePoint& q : db.views[i].points) {
      const Eigen::Vector2d p(q.u, q.v);
      // The dataset's point is the truth's projection of the board point.
      const Eigen::Vector3d X = db.phantom.at(q.id);
      EXPECT_NEAR(((vb[i].P * X.homogeneous()).hnormalized() - p).norm(), 0, 1e-6);
      // Same ray, twice the focal length in px: twice as far from the principal point.
      if (pa.count(q.id)) {
        EXPECT_NEAR((p - c - 2 * (pa[q.id] - c)).norm(), 0, 1e-6) << q.id;
        ++compared;
      }
      // The image shows the crossing there: the dark cross's centroid within 0.1 px (cells
      // are 69 px, so no dot enters the window; the centre dot is left out).
      if (p.x() > 20 && p.y() > 20 && p.x() < 1003 && p.y() < 1003 && q.id != 364) {
        EXPECT_LT((dark_centroid(img, p) - p).norm(), 0.1) << "view " << i << " id " << q.id;
        ++centroids;
      }
    }
  }
  EXPECT_GT(compared, 100);
  EXPECT_GT(centroids, 100);
  std::system(("rm -rf " + a + " " + b).c_str());
}

TEST(XrayCli, InvertedPngIsTheExactComplement) {
  const std::string a = temp_dir("plain"), b = temp_dir("inv");
  const std::string common = " --views 20:-30 --photons 3000 --bits 12 --supersample 1";
  ASSERT_EQ(run("-o " + a + common), 0);
  ASSERT_EQ(run("-o " + b + common + " --invert"), 0);
  const cv::Mat x = cv::imread(a + "/view_000.png", cv::IMREAD_UNCHANGED);
  const cv::Mat y = cv::imread(b + "/view_000.png", cv::IMREAD_UNCHANGED);
  ASSERT_EQ(x.type(), CV_16U);
  ASSERT_EQ(y.type(), CV_16U);
  cv::Mat sum;
  cv::add(x, y, sum, cv::noArray(), CV_32S);
  double lo, hi;
  cv::minMaxLoc(sum, &lo, &hi);
  EXPECT_EQ(lo, 4095);
  EXPECT_EQ(hi, 4095);
  cv::minMaxLoc(x, &lo, &hi);
  EXPECT_LT(lo, hi);  // not a constant image
  const Json t = read_json(b + "/truth.json");
  ASSERT_TRUE(t);
  EXPECT_TRUE(cJSON_IsTrue(cJSON_GetObjectItem(cJSON_GetObjectItem(t.get(), "rendering"), "invert")));
  std::system(("rm -rf " + a + " " + b).c_str());
}

TEST(XrayCli, ConditionOptionsOutOfRangeAreUsageErrorsNamingThem) {
  const std::string d = temp_dir("bad");
  const std::string v = " --views 0:0 --supersample 1";
  struct Case {
    std::string args, names;
  };
  for (const Case& c : {Case{"--pixel-mm 0.1", "--pixel-mm"}, Case{"--pixel-mm 0.5", "--pixel-mm"},
                        Case{"--wire-mm 0", "--wire-mm"}, Case{"--wire-mm 12", "--wire-mm"},
                        Case{"--wire-profile square", "--wire-profile"},
                        Case{"--size 100", "--size"}, Case{"--focal-blur -1", "--focal-blur"},
                        Case{"--invert --dicom", "--invert"},
                        Case{"--no-clutter-bars", "--no-clutter-bars"}}) {
    std::string err;
    EXPECT_EQ(run("-o " + d + v + " " + c.args, &err), 2) << c.args;
    EXPECT_NE(err.find(c.names), std::string::npos) << c.args << ": " << err;
    EXPECT_NE(access(d.c_str(), F_OK), 0) << c.args << " left " << d;
  }
}

}  // namespace
}  // namespace carm::fit
