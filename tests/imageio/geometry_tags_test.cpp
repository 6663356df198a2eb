// The acquisition geometry of a whole run judged at once (issue 12, "Files went unseen"):
// empty tags named as empty, once per run with a count; a PNG never asked for DICOM tags;
// real console files found by content under .IMA and extension-less names.
#include <gtest/gtest.h>

#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <string>
#include <vector>

#include "dicom_test_files.hpp"
#include "test_files.hpp"
#include "imageio/imageio.hpp"

using namespace carm::fit;
using namespace carm::fit::test;
namespace fs = std::filesystem;

namespace {

std::string run_refusal(const std::vector<std::string>& paths,
                        const std::vector<GeometryOverride>& ov = {}) {
  try {
    require_geometry_all(paths, ov);
  } catch (const ImageError& e) {
    return e.what();
  }
  return "accepted";
}

int count_of(const std::string& s, const std::string& what) {
  int n = 0;
  for (std::size_t at = s.find(what); at != std::string::npos; at = s.find(what, at + 1)) ++n;
  return n;
}

std::string real_file(const char* name) {
  const std::string p = std::string(CARM_SHARED_DIR) + "/data/dicom-ge-innova-phantom/" + name;
  return fs::exists(p) ? p : "";
}

}  // namespace

TEST(RunGeometry, EmptyAngleTagsAreNamedOnceWithACountNotAsMissing) {
  const std::string d = fresh_dir("empty");
  std::vector<std::string> files;
  for (int i = 1; i <= 5; ++i) {
    files.push_back(write_xa(d + "/IMG000" + std::to_string(i) + ".IMA"));
    edit_dicom(files.back(), {{DCM_PositionerPrimaryAngle, ""}, {DCM_PositionerSecondaryAngle, ""}});
  }
  const std::string e = run_refusal(files);
  EXPECT_EQ(e.find('\n'), std::string::npos) << e;
  EXPECT_EQ(e.rfind("5 of 5 images lack a usable acquisition geometry: ", 0), 0u) << e;
  EXPECT_EQ(count_of(e, "(0018,1510) PositionerPrimaryAngle: present but empty in 5 files ("), 1) << e;
  EXPECT_EQ(count_of(e, "(0018,1511) PositionerSecondaryAngle: present but empty in 5 files ("), 1) << e;
  EXPECT_EQ(e.find("missing"), std::string::npos) << e;
  // The first three files by name, then how many more; the SID (present) is not asked for.
  EXPECT_NE(e.find(files[0] + ", " + files[1] + ", " + files[2] + " and 2 more)"), std::string::npos) << e;
  EXPECT_EQ(e.find(files[3]), std::string::npos) << e;
  EXPECT_NE(e.find("supply the values (carm-detect --alpha DEG, --beta DEG or"), std::string::npos) << e;
  EXPECT_EQ(e.find("--sid"), std::string::npos) << e;
  // Supplied angles for every file make the run usable.
  GeometryOverride ov;
  ov.alpha_deg = 0;
  ov.beta_deg = 0;
  EXPECT_EQ(run_refusal(files, std::vector<GeometryOverride>(files.size(), ov)), "accepted");
  fs::remove_all(d);
}

TEST(RunGeometry, StatesAreGroupedApartAndOneBadFileKeepsItsOwnMessage) {
  const std::string d = fresh_dir("mixed");
  std::vector<std::string> files;
  for (int i = 0; i < 4; ++i) files.push_back(write_xa(d + "/v" + std::to_string(i)));
  edit_dicom(files[1], {{DCM_DistanceSourceToDetector, nullptr}});
  // One file without its SID: that file's message, as require_geometry gives it.
  EXPECT_EQ(run_refusal(files).rfind(files[1] + ": (0018,1110) DistanceSourceToDetector: missing; "
                                     "supply the value (carm-detect --sid MM",
                                     0),
            0u)
      << run_refusal(files);
  edit_dicom(files[2], {{DCM_DistanceSourceToDetector, "  "}});
  edit_dicom(files[3], {{DCM_DistanceSourceToDetector, "9000"}});
  const std::string e = run_refusal(files);
  EXPECT_EQ(e.rfind("3 of 4 images lack", 0), 0u) << e;
  EXPECT_NE(e.find("(0018,1110) DistanceSourceToDetector: missing in 1 file (" + files[1] + ")"),
            std::string::npos)
      << e;
  EXPECT_NE(e.find("(0018,1110) DistanceSourceToDetector: present but empty in 1 file (" + files[2] + ")"),
            std::string::npos)
      << e;
  EXPECT_NE(e.find("(0018,1110) DistanceSourceToDetector: present but invalid (first: 9000 mm is "
                   "outside [300, 2000] mm) in 1 file (" + files[3] + ")"),
            std::string::npos)
      << e;
  EXPECT_EQ(e.find(files[0]), std::string::npos) << e;
  fs::remove_all(d);
}

TEST(RunGeometry, PngIsNeverAskedForDicomTags) {
  const std::string d = fresh_dir("png");
  const std::string png = d + "/view1.png", png2 = d + "/view2.png";
  cv::imwrite(png, cv::Mat(16, 16, CV_8U, cv::Scalar(80)));
  cv::imwrite(png2, cv::Mat(16, 16, CV_8U, cv::Scalar(80)));
  ImageMeta m;
  read_image_frames(png, &m);
  std::string e;
  try {
    require_geometry(&m, png, GeometryOverride());
  } catch (const ImageError& x) {
    e = x.what();
  }
  EXPECT_EQ(e.rfind(png + ": a PNG file carries no acquisition geometry (it has no DICOM tags): "
                          "alpha, beta, SID unknown; supply the values (carm-detect --alpha DEG, "
                          "--beta DEG, --sid MM",
                    0),
            0u)
      << e;
  EXPECT_EQ(e.find("(00"), std::string::npos) << e;  // no DICOM tag named
  const std::string all = run_refusal({png, png2});
  EXPECT_EQ(all.find("(00"), std::string::npos) << all;
  EXPECT_NE(all.find("a PNG file carries no acquisition geometry (it has no DICOM tags): alpha, "
                     "beta, SID unknown in 2 files"),
            std::string::npos)
      << all;
  GeometryOverride ov;
  ov.alpha_deg = 10;
  ov.beta_deg = 0;
  ov.sid_mm = 1000;
  EXPECT_EQ(run_refusal({png, png2}, {ov, ov}), "accepted");
  fs::remove_all(d);
}

TEST(RunGeometry, EmptySpacingWarningCountsTheFiles) {
  const std::string w = empty_spacing_warning({"a/1.IMA", "a/2.IMA", "a/3.IMA", "a/4.IMA"},
                                              "(0018,1164) ImagerPixelSpacing", 10);
  EXPECT_EQ(w, "(0018,1164) ImagerPixelSpacing: present but empty in 4 files (a/1.IMA, a/2.IMA, "
               "a/3.IMA and 1 more) of 10 images; no pixel pitch taken from them");
}

// Real GE console exports (JPEG lossless, multi-frame) renamed as a Siemens console and a
// PACS name them: found by content, read with their tags; emptied angle tags (edited in
// the file's own transfer syntax) are named as empty.
TEST(RunGeometry, RealConsoleFilesUnderImaAndNoExtension) {
  const std::string im6 = real_file("IM6.dcm"), im8 = real_file("IM8.dcm");
  if (im6.empty() || im8.empty()) GTEST_SKIP() << "../shared/data/dicom-ge-innova-phantom not found";
  const std::string d = fresh_dir("real");
  fs::copy_file(im6, d + "/IM6.IMA");
  fs::copy_file(im8, d + "/IM8");
  const ImageFolderListing l = list_image_folder(d);
  ASSERT_EQ(l.images.size(), 2u) << skipped_files_line(d, l);
  EXPECT_TRUE(l.skipped.empty()) << skipped_files_line(d, l);
  EXPECT_EQ(run_refusal(l.images), "accepted");
  for (const std::string& p : l.images)
    edit_dicom(p, {{DCM_PositionerPrimaryAngle, ""}, {DCM_PositionerSecondaryAngle, ""}}, EXS_Unknown);
  const std::string e = run_refusal(l.images);
  EXPECT_NE(e.find("(0018,1510) PositionerPrimaryAngle: present but empty in 2 files (" + d + "/IM6.IMA, " +
                   d + "/IM8)"),
            std::string::npos)
      << e;
  EXPECT_EQ(e.find("missing"), std::string::npos) << e;
  // The edited files still decode: the pixels were kept compressed as they were.
  ImageMeta m;
  EXPECT_EQ(read_image_frames(d + "/IM8", &m).size(), 8u);
  EXPECT_EQ(m.alpha_tag.status, TagStatus::empty);
  EXPECT_EQ(m.sid_mm, 976);
  fs::remove_all(d);
}
