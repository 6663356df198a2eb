// Image files told by content, DICOM tags told apart (missing / empty / invalid), and the
// decoding limits checked from the header (issue 9, items 5 and 6). The DICOM files are
// written by carm's writer, then edited with DCMTK here; the PNG and TIFF headers are built
// byte by byte, so no test shares the code under test.
#include "imageio/imageio.hpp"
#include "dicom_test_files.hpp"
#include "test_files.hpp"

#include <dcmtk/config/osconfig.h>
#include <dcmtk/dcmdata/dcdeftag.h>
#include <dcmtk/dcmdata/dcfilefo.h>
#include <gtest/gtest.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>
#include <zlib.h>

#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <string>
#include <vector>

using namespace carm::fit;
using namespace carm::fit::test;
namespace fs = std::filesystem;

namespace {

void write_bytes(const std::string& path, const std::string& bytes) {
  std::ofstream(path, std::ios::binary).write(bytes.data(), std::streamsize(bytes.size()));
}

// The data set of `src` alone, without the preamble and the meta header, as some PACS and
// old consoles export it.
void write_raw_dataset(const std::string& src, const std::string& dst, E_TransferSyntax xfer) {
  DcmFileFormat ff;
  ASSERT_TRUE(ff.loadFile(src.c_str()).good());
  ff.loadAllDataIntoMemory();
  ASSERT_TRUE(ff.getDataset()->saveFile(dst.c_str(), xfer).good());
}

std::string be32(std::uint32_t v) {
  return {char(v >> 24), char(v >> 16), char(v >> 8), char(v)};
}

std::string png_chunk(const std::string& type, const std::string& data) {
  const std::string td = type + data;
  const std::uint32_t crc =
      std::uint32_t(crc32(0L, reinterpret_cast<const Bytef*>(td.data()), uInt(td.size())));
  return be32(std::uint32_t(data.size())) + td + be32(crc);
}

std::string png_ihdr(std::uint32_t w, std::uint32_t h, int depth, int colour) {
  return std::string("\x89PNG\r\n\x1a\n", 8) +
         png_chunk("IHDR", be32(w) + be32(h) + char(depth) + char(colour) + std::string(3, '\0'));
}

// A valid 8-bit grey PNG of w x h zero pixels, deflated row by row (so the test itself
// never holds the image): 20000 x 20000 is a 390 kB file that decodes to 400 MB.
void write_zero_png(const std::string& path, std::uint32_t w, std::uint32_t h) {
  z_stream z{};
  ASSERT_EQ(deflateInit(&z, 1), Z_OK);
  std::string idat;
  std::vector<unsigned char> row(w + 1, 0), out(1 << 16);
  for (std::uint32_t r = 0; r <= h; ++r) {
    const bool last = r == h;
    z.next_in = last ? nullptr : row.data();
    z.avail_in = last ? 0 : uInt(row.size());
    do {
      z.next_out = out.data();
      z.avail_out = uInt(out.size());
      deflate(&z, last ? Z_FINISH : Z_NO_FLUSH);
      idat.append(reinterpret_cast<char*>(out.data()), out.size() - z.avail_out);
    } while (z.avail_out == 0);
  }
  deflateEnd(&z);
  write_bytes(path, png_ihdr(w, h, 8, 0) + png_chunk("IDAT", idat) + png_chunk("IEND", ""));
}

std::string le16(std::uint16_t v) { return {char(v), char(v >> 8)}; }
std::string le32(std::uint32_t v) { return {char(v), char(v >> 8), char(v >> 16), char(v >> 24)}; }

// A little-endian TIFF whose first directory says w x h, 8-bit grey, and holds no strips.
std::string tiff_header(std::uint32_t w, std::uint32_t h) {
  std::string t = std::string("II*\0", 4) + le32(8) + le16(3);
  t += le16(256) + le16(4) + le32(1) + le32(w);  // ImageWidth, LONG
  t += le16(257) + le16(4) + le32(1) + le32(h);  // ImageLength, LONG
  t += le16(258) + le16(3) + le32(1) + le32(8);  // BitsPerSample, SHORT
  return t + le32(0);
}

std::string refusal(const std::string& path) {
  try {
    read_image_frames(path, nullptr);
  } catch (const ImageError& e) {
    return e.what();
  } catch (const std::exception& e) {
    return std::string("not an ImageError: ") + e.what();
  }
  return "accepted";
}

std::string geometry_refusal(const std::string& path, const GeometryOverride& ov = {}) {
  ImageMeta m;
  read_image_frames(path, &m);
  try {
    require_geometry(&m, path, ov);
  } catch (const ImageError& e) {
    return e.what();
  }
  return "accepted";
}

}  // namespace

// --- Files told by content -------------------------------------------------------------

TEST(ImageFolder, DicomFoundByContentWhateverTheNameOthersListed) {
  const std::string d = fresh_dir("folder");
  write_xa(d + "/IMG0001.IMA");  // Siemens export
  write_xa(d + "/IM00002");      // PACS export, no extension
  write_xa(d + "/view.dcm");
  cv::Mat g(16, 16, CV_8U, cv::Scalar(100));
  cv::imwrite(d + "/plain.png", g);
  cv::imwrite(d + "/photo.jpg", g);
  cv::imwrite(d + "/plain2.png", g);
  fs::rename(d + "/plain2.png", d + "/disguised.png.bak");  // a PNG by content only
  write_bytes(d + "/notes.txt", "P5 angles: 20, -10\n");  // starts like a PNM header
  write_bytes(d + "/dataset.json", "{\"format\": \"carm-dataset\"}\n");
  write_bytes(d + "/junk.png", "not a png at all");
  write_bytes(d + "/empty.IMA", "");
  fs::create_directories(d + "/overlays");
  // DICOM without an image (a DICOMDIR, a report): no Pixel Data.
  write_xa(d + "/DICOMDIR");
  edit_dicom(d + "/DICOMDIR", {{DCM_PixelData, nullptr}});

  const ImageFolderListing l = list_image_folder(d);
  std::vector<std::string> names;
  for (const std::string& p : l.images) names.push_back(fs::path(p).filename().string());
  EXPECT_EQ(names, (std::vector<std::string>{"IM00002", "IMG0001.IMA", "disguised.png.bak",
                                             "plain.png", "view.dcm"}));
  std::vector<std::string> skipped;
  for (const SkippedFile& s : l.skipped) skipped.push_back(fs::path(s.path).filename().string());
  EXPECT_EQ(skipped, (std::vector<std::string>{"DICOMDIR", "dataset.json", "empty.IMA", "junk.png",
                                               "notes.txt", "overlays", "photo.jpg"}));
  for (const SkippedFile& s : l.skipped) {
    EXPECT_FALSE(s.reason.empty()) << s.path;
    if (fs::path(s.path).filename() == "photo.jpg") {
      EXPECT_NE(s.reason.find("JPEG"), std::string::npos);
    }
    if (fs::path(s.path).filename() == "DICOMDIR") {
      EXPECT_NE(s.reason.find("(7FE0,0010)"), std::string::npos) << s.reason;
    }
  }
  // Read directly, the same file is refused naming the element.
  try {
    read_image_frames(d + "/DICOMDIR", nullptr);
    ADD_FAILURE() << "DICOM without Pixel Data accepted";
  } catch (const ImageError& e) {
    EXPECT_EQ(std::string(e.what()), d + "/DICOMDIR: (7FE0,0010) PixelData: missing; the DICOM file holds no image");
  }
  // One line names every skipped file and why.
  const std::string line = skipped_files_line(d, l);
  EXPECT_EQ(line.find('\n'), std::string::npos);
  EXPECT_EQ(line.rfind(d + ": skipped 7 files: ", 0), 0u) << line;
  for (const std::string& n : skipped) EXPECT_NE(line.find(n), std::string::npos) << n << ": " << line;
  EXPECT_NE(line.find("not an image"), std::string::npos) << line;
  // The .IMA file reads with its tags.
  ImageMeta m;
  ASSERT_EQ(read_image_frames(d + "/IMG0001.IMA", &m).size(), 1u);
  EXPECT_TRUE(m.is_dicom && m.has_alpha && m.alpha_deg == 20);
  fs::remove_all(d);
}

TEST(DicomContent, DataSetWithoutPreambleIsDicom) {
  const std::string d = fresh_dir("raw");
  const std::string part10 = write_xa(d + "/part10.dcm");
  const cv::Mat want = read_dicom_frames(part10, nullptr)[0];
  for (E_TransferSyntax x : {EXS_LittleEndianImplicit, EXS_LittleEndianExplicit}) {
    const std::string raw = d + "/raw" + std::to_string(int(x));
    write_raw_dataset(part10, raw, x);
    ASSERT_NE(file_bytes(raw).substr(128, 4), "DICM");
    EXPECT_TRUE(is_dicom_file(raw)) << DcmXfer(x).getXferName();
    ImageMeta m;
    std::vector<cv::Mat> frames;
    ASSERT_NO_THROW(frames = read_image_frames(raw, &m)) << DcmXfer(x).getXferName();
    ASSERT_EQ(frames.size(), 1u);
    EXPECT_EQ(cv::norm(frames[0], want, cv::NORM_INF), 0.0);
    EXPECT_TRUE(m.has_alpha && m.has_beta && m.has_sid && m.has_spacing);
    EXPECT_EQ(m.sid_mm, 1000);
  }
  // What must not pass for DICOM: text, JSON, PNG, and bytes that start like group 0008
  // but do not go on as DICOM elements.
  write_bytes(d + "/t.json", "{\"views\": []}\n");
  write_bytes(d + "/g8", std::string("\x08\x00\x05\x00\xff\xff\x00\x10", 8) + std::string(300, 'x'));
  write_bytes(d + "/g8b", std::string("\x08\x00\x05\x00\x03\x00\x00\x00", 8) + std::string(300, 'x'));
  cv::imwrite(d + "/p.png", cv::Mat(8, 8, CV_8U, cv::Scalar(1)));
  for (const char* n : {"t.json", "g8", "g8b", "p.png"}) EXPECT_FALSE(is_dicom_file(d + "/" + n)) << n;
  fs::remove_all(d);
}

TEST(ImageFormats, JpegIsRefusedWithTheReasonNotAskedForTags) {
  const std::string p = testing::TempDir() + "carm_view.jpg";
  cv::imwrite(p, cv::Mat(32, 32, CV_8U, cv::Scalar(90)));
  const std::string e = refusal(p);
  EXPECT_EQ(e.rfind(p + ": JPEG", 0), 0u) << e;
  EXPECT_EQ(e.find("(0018,1510)"), std::string::npos) << e;
  std::remove(p.c_str());
}

// --- DICOM tags: every problem at once, each worded by its state ------------------------

TEST(DicomTags, EveryBadTagIsNamedAtOnceEmptyIsNotMissing) {
  const std::string p = write_xa(testing::TempDir() + "carm_badtags.dcm");
  edit_dicom(p, {{DCM_PositionerPrimaryAngle, nullptr},
                 {DCM_PositionerSecondaryAngle, ""},
                 {DCM_DistanceSourceToDetector, "-1000"},
                 {DCM_ImagerPixelSpacing, "abc\\abc"}});
  const std::string e = geometry_refusal(p);
  EXPECT_EQ(e.find('\n'), std::string::npos);
  EXPECT_EQ(e.rfind(p + ": (0018,1510) PositionerPrimaryAngle: missing; "
                        "(0018,1511) PositionerSecondaryAngle: present but empty; "
                        "(0018,1110) DistanceSourceToDetector: present but invalid: -1000 mm is "
                        "outside [300, 2000] mm; "
                        "(0018,1164) ImagerPixelSpacing: present but invalid: \"abc\" is not a "
                        "number; supply the values (carm-detect --alpha DEG, --beta DEG, --sid MM",
                    0),
            0u)
      << e;
  // Supplied values replace the tags; the nonsense pitch is still named.
  GeometryOverride ov;
  ov.alpha_deg = 20;
  ov.beta_deg = -10;
  ov.sid_mm = 1000;
  const std::string e2 = geometry_refusal(p, ov);
  EXPECT_EQ(e2.rfind(p + ": (0018,1164) ImagerPixelSpacing: present but invalid", 0), 0u) << e2;
  edit_dicom(p, {{DCM_ImagerPixelSpacing, nullptr}});
  EXPECT_EQ(geometry_refusal(p, ov), "accepted");
  std::remove(p.c_str());
}

TEST(DicomTags, ZeroNonNumbersAndOutOfRangeAreInvalidNotMissing) {
  const std::string p = testing::TempDir() + "carm_onetag.dcm";
  struct Case {
    DcmTagKey key;
    const char* value;
    const char* expect;
  };
  const Case cases[] = {
      {DCM_DistanceSourceToDetector, "0", "(0018,1110) DistanceSourceToDetector: present but invalid: 0 mm is outside"},
      {DCM_DistanceSourceToDetector, "100.0", "present but invalid: 100 mm is outside [300, 2000] mm"},
      {DCM_PositionerPrimaryAngle, "abc", "(0018,1510) PositionerPrimaryAngle: present but invalid: \"abc\" is not a number"},
      {DCM_PositionerPrimaryAngle, "350", "present but invalid: 350 deg is outside [-185, 185] deg"},
      {DCM_PositionerPrimaryAngle, "  ", "(0018,1510) PositionerPrimaryAngle: present but empty"},
      {DCM_PositionerSecondaryAngle, "-1000", "(0018,1511) PositionerSecondaryAngle: present but invalid: -1000 deg is outside [-95, 95] deg"},
      {DCM_ImagerPixelSpacing, "0\\0", "(0018,1164) ImagerPixelSpacing: present but invalid: 0 mm is outside [0.05, 2] mm"},
  };
  for (const Case& c : cases) {
    write_xa(p);
    edit_dicom(p, {{c.key, c.value}});
    const std::string e = geometry_refusal(p);
    EXPECT_NE(e.find(c.expect), std::string::npos) << c.value << ": " << e;
    EXPECT_EQ(e.find("missing"), std::string::npos) << c.value << ": " << e;
  }
  std::remove(p.c_str());
}

TEST(DicomTags, PixelSpacingFromPixelSpacingWhenNotCalibrated) {
  const std::string p = testing::TempDir() + "carm_ps.dcm";
  write_xa(p);
  edit_dicom(p, {{DCM_ImagerPixelSpacing, nullptr}, {DCM_PixelSpacing, "0.3\\0.3"}});
  ImageMeta m = read_dicom_meta(p);
  EXPECT_TRUE(m.has_spacing);
  EXPECT_EQ(m.pixel_spacing_mm, 0.3);
  EXPECT_EQ(m.spacing_tag.tag, "(0028,0030) PixelSpacing");
  // Calibrated to an object (the isocentre, a ruler): not the detector pitch.
  edit_dicom(p, {{DCM_PixelSpacingCalibrationType, "GEOMETRY"}});
  m = read_dicom_meta(p);
  EXPECT_FALSE(m.has_spacing);
  std::remove(p.c_str());
}

// --- Decoding limits, from the header ---------------------------------------------------

// The refusal comes from the header: the child that reads a 20000 x 20000 PNG (400 MB
// decoded; 11.5 GB through detection before this check) stays far below that, under an
// address-space cap that a decode would break.
TEST(ImageLimits, HugePngIsRefusedFromItsHeaderWithLowMemory) {
  const std::string p = testing::TempDir() + "carm_huge.png";
  write_zero_png(p, 20000, 20000);
  ASSERT_LT(fs::file_size(p), 2u << 20);
  int fd[2];
  ASSERT_EQ(pipe(fd), 0);
  const pid_t pid = fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    close(fd[0]);
    const std::string e = refusal(p);
    rusage ru{};
    getrusage(RUSAGE_SELF, &ru);
    const std::string report = std::to_string(ru.ru_maxrss) + " " + e;
    (void)!write(fd[1], report.data(), report.size());
    _exit(0);
  }
  close(fd[1]);
  std::string report;
  char buf[512];
  for (ssize_t n; (n = read(fd[0], buf, sizeof buf)) > 0;) report.append(buf, size_t(n));
  close(fd[0]);
  int status = 0;
  waitpid(pid, &status, 0);
  ASSERT_TRUE(WIFEXITED(status)) << report;
  const long maxrss_kb = std::stol(report);
  const std::string e = report.substr(report.find(' ') + 1);
  EXPECT_EQ(e.rfind(p + ": PNG IHDR width x height: 20000 x 20000 = 381.5 Mpx is above the "
                        "limit of 64.0 Mpx (67108864 pixels) per image",
                    0),
            0u)
      << e;
  EXPECT_LT(maxrss_kb, 200 * 1024) << "the child grew to " << maxrss_kb << " kB";
  std::remove(p.c_str());
}

TEST(ImageLimits, ForgedPngHeadersNameTheFileInPlainWords) {
  const std::string p = testing::TempDir() + "carm_forged.png";
  struct Case {
    std::string bytes;
    const char* expect;
  };
  std::string bad_crc = png_ihdr(64, 64, 8, 0);
  bad_crc[bad_crc.size() - 1] ^= 1;
  const Case cases[] = {
      // OpenCV itself answers this one with an assertion that names no file.
      {png_ihdr(60000, 60000, 16, 6) + png_chunk("IEND", ""), "PNG IHDR width x height: 60000 x 60000"},
      {bad_crc + png_chunk("IEND", ""), "PNG IHDR: the header checksum (CRC) is wrong"},
      {png_ihdr(64, 64, 7, 0) + png_chunk("IEND", ""), "PNG IHDR: bit depth 7 with colour type 0"},
      {png_ihdr(64, 64, 8, 0) + png_chunk("IDAT", "garbage") + png_chunk("IEND", ""),
       "PNG IDAT: the compressed pixel data is damaged"},
      {png_ihdr(64, 64, 8, 0) + png_chunk("IDAT", std::string("\x78\x01", 2)) + png_chunk("IEND", ""),
       "PNG IDAT: the pixel data is cut short"},
      {png_ihdr(64, 64, 8, 0), "PNG: the file ends before its IEND chunk"},
      {std::string("\x89PNG\r\n\x1a\n", 8) + "short", "PNG IHDR: the file ends inside the header"},
  };
  for (const Case& c : cases) {
    write_bytes(p, c.bytes);
    const std::string e = refusal(p);
    EXPECT_EQ(e.rfind(p + ": ", 0), 0u) << e;
    EXPECT_NE(e.find(c.expect), std::string::npos) << e;
    EXPECT_EQ(e.find("OpenCV"), std::string::npos) << e;
  }
  std::remove(p.c_str());
}

TEST(ImageLimits, HugeTiffIsRefusedFromItsHeader) {
  const std::string p = testing::TempDir() + "carm_huge.tif";
  write_bytes(p, tiff_header(20000, 20000));
  const std::string e = refusal(p);
  EXPECT_EQ(e.rfind(p + ": TIFF ImageWidth x ImageLength: 20000 x 20000", 0), 0u) << e;
  EXPECT_NE(e.find("above the limit"), std::string::npos) << e;
  write_bytes(p, std::string("II*\0", 4) + le32(1000000));  // first directory past the end
  EXPECT_NE(refusal(p).find(p + ": TIFF header: the first image directory lies outside"),
            std::string::npos)
      << refusal(p);
  std::remove(p.c_str());
}

// A header that passes the checks over pixel data that is cut short: OpenCV's imread prints
// its decoder's raw text to stderr itself; the tools' message must be the only line.
TEST(ImageLimits, TruncatedPixelDataGivesOneMessageAndNoOpenCvText) {
  const std::string pgm = testing::TempDir() + "carm_cut.pgm";
  const std::string tif = testing::TempDir() + "carm_cut.tif";
  write_bytes(pgm, std::string("P5 3 3 255\n\x00", 12));
  // 64 x 64 grey, one 4096-byte strip at byte 200 of which the file holds 100 bytes
  std::string t = std::string("II*\0", 4) + le32(8) + le16(9);
  const std::uint16_t entries[9][3] = {{256, 4, 64}, {257, 4, 64}, {258, 3, 8},
                                       {259, 3, 1},  {262, 3, 1},  {273, 4, 200},
                                       {277, 3, 1},  {278, 4, 64}, {279, 4, 4096}};
  for (const auto& en : entries) t += le16(en[0]) + le16(en[1]) + le32(1) + le32(en[2]);
  t += le32(0);
  t.resize(200, '\0');
  write_bytes(tif, t + std::string(100, '\x40'));
  for (const std::string& p : {pgm, tif}) {
    testing::internal::CaptureStderr();
    const std::string e = refusal(p);
    const std::string printed = testing::internal::GetCapturedStderr();
    EXPECT_EQ(e.rfind(p + ": ", 0), 0u) << e;
    EXPECT_NE(e.find("pixel data: cannot be decoded"), std::string::npos) << e;
    EXPECT_EQ(printed, "") << p;
  }
  std::remove(pgm.c_str());
  std::remove(tif.c_str());
}

// DCMTK logs what it finds in a damaged file ("W: DcmItem: Length of element (0101,0101) is
// odd", "E: DcmElement: ...") to stderr by itself; the tools' message must be the only line.
TEST(DicomContent, DamagedFileGivesOneMessageAndNoDcmtkLog) {
  const std::string p = testing::TempDir() + "carm_damaged.dcm";
  write_bytes(p, std::string(128, '\0') + "DICM" + std::string(64, '\x01'));
  testing::internal::CaptureStderr();
  const std::string e = refusal(p);
  const std::string printed = testing::internal::GetCapturedStderr();
  EXPECT_EQ(e.rfind(p + ": not a readable DICOM file", 0), 0u) << e;
  EXPECT_EQ(printed, "");
  std::remove(p.c_str());
}

TEST(ImageLimits, HugeDicomIsRefusedFromRowsColumnsAndFrames) {
  const std::string p = testing::TempDir() + "carm_huge.dcm";
  write_xa(p);
  edit_dicom(p, {{DCM_Rows, "10000"}, {DCM_Columns, "10000"}});
  std::string e = refusal(p);
  EXPECT_EQ(e.rfind(p + ": (0028,0010) Rows x (0028,0011) Columns: 10000 x 10000 = 95.4 Mpx is "
                        "above the limit of 64.0 Mpx",
                    0),
            0u)
      << e;
  write_xa(p);
  edit_dicom(p, {{DCM_Rows, "1024"}, {DCM_Columns, "1024"}, {DCM_NumberOfFrames, "300"}});
  e = refusal(p);
  EXPECT_NE(e.find(p + ": (0028,0010) Rows x (0028,0011) Columns x (0028,0008) NumberOfFrames: "
                       "300 frames of 1024 x 1024"),
            std::string::npos)
      << e;
  EXPECT_NE(e.find("above the limit of 256.0 Mpx per file"), std::string::npos) << e;
  write_xa(p);
  edit_dicom(p, {{DCM_NumberOfFrames, "abc"}});
  e = refusal(p);
  EXPECT_NE(e.find(p + ": (0028,0008) NumberOfFrames: present but invalid: \"abc\""), std::string::npos) << e;
  std::remove(p.c_str());
}
