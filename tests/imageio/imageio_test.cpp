// DICOM reading against the real GE Innova files (tags listed in ../shared/data/README.md,
// which were read by other software), PNG round trip, the missing-tag messages, and the
// DICOM writer read back (pixels, tags, multi-frame, MONOCHROME1, a tag left out).
#include "imageio/imageio.hpp"
#include "test_files.hpp"

#include <gtest/gtest.h>

#include <cstdint>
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
  m.is_dicom = true;  // a DICOM header without the tags (a PNG is never asked for tags)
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

// --- The DICOM writer, read back by the reader and checked byte-wise --------------------

namespace {

ImageMeta board_meta() {
  ImageMeta m;
  m.bits_stored = 14;
  m.has_alpha = m.has_beta = m.has_sid = m.has_spacing = true;
  m.alpha_deg = -37.5;
  m.beta_deg = 12.25;
  m.sid_mm = 1150;
  m.pixel_spacing_mm = 0.4;
  m.manufacturer = "carm";
  m.model = "carm-xray-sim";
  return m;
}

cv::Mat random_frame(int rows, int cols, int bits, int seed) {
  cv::Mat f(rows, cols, CV_16U);
  cv::RNG rng(seed);
  rng.fill(f, cv::RNG::UNIFORM, 0, 1 << bits);  // upper bound exclusive
  return f;
}

}  // namespace

TEST(DicomWriter, SingleFrameRoundTrip) {
  const std::string p = testing::TempDir() + "carm_rt_single.dcm";
  const ImageMeta in = board_meta();
  cv::Mat img = random_frame(61, 77, 14, 1);  // not square: rows/columns not swapped
  img.at<std::uint16_t>(0, 0) = (1 << 14) - 1;
  img.at<std::uint16_t>(60, 76) = 0;
  write_dicom_atomic(p, {img}, in);
  EXPECT_TRUE(is_dicom_file(p));
  EXPECT_FALSE(std::ifstream(p + ".tmp").good()) << "temporary file left behind";
  ImageMeta head = read_dicom_meta(p);
  ImageMeta m;
  std::vector<cv::Mat> back = read_dicom_frames(p, &m);
  for (const ImageMeta* x : {&head, &m}) {
    EXPECT_TRUE(x->is_dicom);
    EXPECT_EQ(x->width, 77);
    EXPECT_EQ(x->height, 61);
    EXPECT_EQ(x->frames, 1);
    EXPECT_EQ(x->bits_stored, 14);
    EXPECT_TRUE(x->has_alpha && x->has_beta && x->has_sid && x->has_spacing);
    EXPECT_EQ(x->alpha_deg, -37.5);
    EXPECT_EQ(x->beta_deg, 12.25);
    EXPECT_EQ(x->sid_mm, 1150);
    EXPECT_EQ(x->pixel_spacing_mm, 0.4);
    EXPECT_EQ(x->manufacturer, "carm");
    EXPECT_EQ(x->model, "carm-xray-sim");
    EXPECT_EQ(x->photometric, "MONOCHROME2");
  }
  ASSERT_EQ(back.size(), 1u);
  ASSERT_EQ(back[0].type(), CV_16U);
  EXPECT_EQ(cv::norm(img, back[0], cv::NORM_INF), 0.0);
  EXPECT_NO_THROW(require_geometry(&m, p, GeometryOverride()));
  // The SOP class and transfer syntax UIDs, found in the bytes without DCMTK.
  const std::string b = file_bytes(p);
  EXPECT_NE(b.find("1.2.840.10008.5.1.4.1.1.12.1"), std::string::npos) << "not XA storage";
  EXPECT_NE(b.find(std::string("1.2.840.10008.1.2.1\0", 20)), std::string::npos)
      << "not explicit VR little endian";
  const std::string primary_angle_ds("\x18\x00\x10\x15\x44\x53", 6);  // (0018,1510) "DS"
  EXPECT_NE(b.find(primary_angle_ds), std::string::npos) << "(0018,1510) not DS";
  std::remove(p.c_str());
}

TEST(DicomWriter, MultiFrameRoundTripAndFreshUids) {
  const std::string p = testing::TempDir() + "carm_rt_multi.dcm";
  const std::string q = testing::TempDir() + "carm_rt_multi2.dcm";
  std::vector<cv::Mat> frames;
  for (int i = 0; i < 3; ++i) frames.push_back(random_frame(40, 48, 16, 10 + i));
  ImageMeta in = board_meta();
  in.bits_stored = 16;
  write_dicom_atomic(p, frames, in);
  write_dicom_atomic(q, frames, in);
  EXPECT_EQ(read_dicom_meta(p).frames, 3);
  ImageMeta m;
  std::vector<cv::Mat> back = read_dicom_frames(p, &m);
  ASSERT_EQ(back.size(), 3u);
  for (int i = 0; i < 3; ++i)
    EXPECT_EQ(cv::norm(frames[i], back[i], cv::NORM_INF), 0.0) << "frame " << i;
  EXPECT_EQ(m.bits_stored, 16);
  // Two writes of the same pixels are two instances: the SOP Instance UIDs (0008,0018) differ.
  auto instance_uid = [](const std::string& bytes) {
    const std::string tag("\x08\x00\x18\x00\x55\x49", 6);  // (0008,0018) "UI"
    const size_t at = bytes.find(tag);
    if (at == std::string::npos || at + 8 > bytes.size()) return std::string();
    const size_t lo = std::uint8_t(bytes[at + 6]), hi = std::uint8_t(bytes[at + 7]);
    const size_t len = lo | hi << 8;
    return bytes.substr(at + 8, len);
  };
  const std::string u1 = instance_uid(file_bytes(p)), u2 = instance_uid(file_bytes(q));
  EXPECT_GT(u1.size(), 10u);
  EXPECT_NE(u1, u2);
  std::remove(p.c_str());
  std::remove(q.c_str());
}

TEST(DicomWriter, Monochrome1StoresInvertedValues) {
  const std::string p = testing::TempDir() + "carm_rt_mono1.dcm";
  ImageMeta in = board_meta();
  in.photometric = "MONOCHROME1";
  const cv::Mat img = random_frame(20, 30, 14, 3);
  write_dicom_atomic(p, {img}, in);
  ImageMeta m;
  std::vector<cv::Mat> back = read_dicom_frames(p, &m);
  EXPECT_EQ(m.photometric, "MONOCHROME1");
  ASSERT_EQ(back.size(), 1u);
  cv::Mat expect(img.size(), CV_16U);
  for (int r = 0; r < img.rows; ++r)
    for (int c = 0; c < img.cols; ++c)
      expect.at<std::uint16_t>(r, c) = std::uint16_t(16383 - img.at<std::uint16_t>(r, c));
  EXPECT_EQ(cv::norm(expect, back[0], cv::NORM_INF), 0.0);
  std::remove(p.c_str());
}

TEST(DicomWriter, FileWithoutPrimaryAngleIsRefusedByName) {
  const std::string p = testing::TempDir() + "carm_no_alpha.dcm";
  ImageMeta in = board_meta();
  in.has_alpha = false;
  in.manufacturer.clear();
  write_dicom_atomic(p, {random_frame(16, 16, 14, 4)}, in);
  ImageMeta m = read_dicom_meta(p);
  EXPECT_FALSE(m.has_alpha);
  EXPECT_TRUE(m.has_beta && m.has_sid);
  EXPECT_EQ(m.manufacturer, "");
  EXPECT_EQ(file_bytes(p).find(std::string("\x18\x00\x10\x15", 4)), std::string::npos)
      << "(0018,1510) written although has_alpha is false";
  try {
    require_geometry(&m, p, GeometryOverride());
    FAIL() << "expected ImageError";
  } catch (const ImageError& e) {
    const std::string s = e.what();
    EXPECT_NE(s.find(p), std::string::npos) << s;
    EXPECT_NE(s.find("(0018,1510)"), std::string::npos) << s;
  }
  std::remove(p.c_str());
}

TEST(DicomWriter, BadInputIsRefusedAndNothingIsLeft) {
  const std::string p = testing::TempDir() + "carm_bad_write.dcm";
  std::remove(p.c_str());
  ImageMeta in = board_meta();  // 14 bits stored
  cv::Mat hot(8, 8, CV_16U, cv::Scalar(1 << 14));
  EXPECT_THROW(write_dicom_atomic(p, {hot}, in), ImageError);
  EXPECT_THROW(write_dicom_atomic(p, {}, in), ImageError);
  EXPECT_THROW(write_dicom_atomic(p, {cv::Mat(8, 8, CV_8U, cv::Scalar(1))}, in), ImageError);
  EXPECT_THROW(write_dicom_atomic(p, {random_frame(8, 8, 14, 5), random_frame(9, 8, 14, 6)}, in),
               ImageError);
  in.photometric = "RGB";
  EXPECT_THROW(write_dicom_atomic(p, {random_frame(8, 8, 14, 7)}, in), ImageError);
  EXPECT_FALSE(std::ifstream(p).good());
  EXPECT_FALSE(std::ifstream(p + ".tmp").good());
  try {
    write_dicom_atomic("/nonexistent-carm-dir/x.dcm", {random_frame(8, 8, 14, 8)}, board_meta());
    FAIL() << "expected ImageError";
  } catch (const ImageError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent-carm-dir/x.dcm"), std::string::npos);
  }
}
