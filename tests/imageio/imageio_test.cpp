// DICOM reading against the real GE Innova files (tags listed in ../shared/data/README.md,
// which were read by other software), PNG round trip, and the missing-tag messages.
#include "imageio/imageio.hpp"

#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>
#include <iterator>
#include <opencv2/core.hpp>
#include <string>

using namespace carm::fit;

namespace {

std::string shared_file(const char* rel) {
  std::string p = std::string(CARM_SHARED_DIR) + "/data/dicom-ge-innova-phantom/" + rel;
  std::ifstream f(p);
  return f.good() ? p : std::string();
}

// Number of JPEG start-of-image markers after the last Pixel Data tag: one per frame in
// an encapsulated JPEG file. A byte scan, so it does not share code with the reader.
int jpeg_streams(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  std::string b((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  const std::string tag("\xe0\x7f\x10\x00", 4), soi("\xff\xd8\xff", 3);
  size_t at = b.rfind(tag);
  int n = 0;
  while (at != std::string::npos && (at = b.find(soi, at + 1)) != std::string::npos) ++n;
  return n;
}

struct Expect {
  const char* file;
  int frames;
  double alpha, beta, sid;
};

void check_real(const Expect& e) {
  const std::string p = shared_file(e.file);
  if (p.empty()) GTEST_SKIP() << "real DICOM " << e.file << " not found under CARM_SHARED_DIR";
  ASSERT_TRUE(is_dicom_file(p));
  ASSERT_EQ(jpeg_streams(p), e.frames);
  ImageMeta head = read_dicom_meta(p);
  EXPECT_EQ(head.frames, e.frames);
  ImageMeta m;
  std::vector<cv::Mat> frames = read_dicom_frames(p, &m);
  ASSERT_EQ(int(frames.size()), e.frames);
  EXPECT_EQ(m.width, 512);
  EXPECT_EQ(m.height, 512);
  EXPECT_TRUE(m.has_alpha && m.has_beta && m.has_sid && m.has_spacing);
  EXPECT_NEAR(m.alpha_deg, e.alpha, 1e-9);
  EXPECT_NEAR(m.beta_deg, e.beta, 1e-9);
  EXPECT_NEAR(m.sid_mm, e.sid, 1e-9);
  EXPECT_NEAR(m.pixel_spacing_mm, 0.390625, 1e-9);
  EXPECT_NE(m.manufacturer.find("GE"), std::string::npos) << m.manufacturer;
  for (const cv::Mat& f : frames) {
    ASSERT_EQ(f.rows, 512);
    ASSERT_EQ(f.cols, 512);
    // A decoded angiogram has structure: not constant, values within bits stored.
    double lo = 0, hi = 0;
    cv::Scalar mean, sd;
    cv::minMaxLoc(f, &lo, &hi);
    cv::meanStdDev(f, mean, sd);
    EXPECT_GT(sd[0], 5.0);
    EXPECT_LT(hi, double(1 << m.bits_stored));
  }
  // Frames of a static phantom are alike but not byte-identical (quantum noise).
  cv::Mat a, b, d;
  frames[0].convertTo(a, CV_32F);
  frames[1].convertTo(b, CV_32F);
  cv::absdiff(a, b, d);
  cv::Scalar md = cv::mean(d);
  cv::Scalar sd_a, mean_a;
  cv::meanStdDev(a, mean_a, sd_a);
  EXPECT_GT(md[0], 0.0);
  EXPECT_LT(md[0], sd_a[0]);
  // Geometry present: require_geometry accepts without overrides.
  EXPECT_NO_THROW(require_geometry(&m, p, GeometryOverride()));
}

}  // namespace

// The data README says "8 and 9 frames" without saying which is which; the files hold
// 9 (IM6) and 8 (IM8) JPEG streams, counted independently of DCMTK by jpeg_streams().
TEST(Dicom, RealGeInnovaIM6) {
  check_real({"IM6.dcm", 9, 24.0, -18.80, 939});
}
TEST(Dicom, RealGeInnovaIM8) {
  check_real({"IM8.dcm", 8, 30.70, 23.60, 976});
}

TEST(Dicom, NotDicomIsRefusedWithTheFileName) {
  const std::string p = testing::TempDir() + "carm_not_dicom.dcm";
  {
    std::ofstream f(p);
    f << "hello";
  }
  EXPECT_FALSE(is_dicom_file(p));
  try {
    read_dicom_meta(p);
    FAIL() << "expected ImageError";
  } catch (const ImageError& e) {
    EXPECT_NE(std::string(e.what()).find(p), std::string::npos);
  }
  std::remove(p.c_str());
}

TEST(Geometry, MissingTagsNameTheTagAndTheFile) {
  ImageMeta m;
  m.has_alpha = true;
  m.alpha_deg = 5;
  try {
    require_geometry(&m, "view7.png", GeometryOverride());
    FAIL() << "expected ImageError";
  } catch (const ImageError& e) {
    const std::string s = e.what();
    EXPECT_NE(s.find("view7.png"), std::string::npos);
    EXPECT_NE(s.find("(0018,1511)"), std::string::npos);
  }
  GeometryOverride ov;
  ov.beta_deg = -3;
  try {
    require_geometry(&m, "view7.png", ov);
    FAIL() << "expected ImageError";
  } catch (const ImageError& e) {
    EXPECT_NE(std::string(e.what()).find("(0018,1110)"), std::string::npos);
  }
  ov.sid_mm = 1000;
  EXPECT_NO_THROW(require_geometry(&m, "view7.png", ov));
  EXPECT_EQ(m.beta_deg, -3);
  EXPECT_EQ(m.sid_mm, 1000);
}

TEST(Png, SixteenBitRoundTrip) {
  cv::Mat img(37, 53, CV_16U);
  cv::randu(img, 0, 65535);
  const std::string p = testing::TempDir() + "carm_rt16.png";
  write_png_atomic(p, img);
  ImageMeta m;
  std::vector<cv::Mat> back = read_image_frames(p, &m);
  ASSERT_EQ(back.size(), 1u);
  EXPECT_EQ(back[0].type(), CV_16U);
  EXPECT_EQ(cv::norm(img, back[0], cv::NORM_INF), 0.0);
  EXPECT_EQ(m.width, 53);
  EXPECT_FALSE(m.has_alpha);
  std::remove(p.c_str());
}

// The folder scans of carm-detect and carm-fit take exactly these names as images.
TEST(ImageFileName, ByExtensionAnyCaseOrNone) {
  using carm::fit::has_image_file_name;
  for (const char* yes : {"a.png", "b.TIF", "c.tiff", "d/IM6.dcm", "e.PGM", "IM00001"})
    EXPECT_TRUE(has_image_file_name(yes)) << yes;
  for (const char* no : {"dataset.json", "truth.json", "model.carm", "notes.txt", "x.jpg"})
    EXPECT_FALSE(has_image_file_name(no)) << no;
}
