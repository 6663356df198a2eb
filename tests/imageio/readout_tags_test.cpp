// The read-out of a run from the DICOM tags (run_readout, imageio.hpp; docs/usage.md,
// "Mirrored read-outs"): (0018,7034) FieldOfViewHorizontalFlip YES = mirrored-u, NO or
// absent = proper; (0018,7032) FieldOfViewRotation 180 = a half turn (no change), 90 / 270
// refused naming the tag; files that disagree refused naming the first of each; --readout
// beats the tags with a note. The files are written here with the tags set by DCMTK.
#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>
#include <string>
#include <vector>

#include "dicom_test_files.hpp"
#include "imageio/imageio.hpp"
#include "test_files.hpp"

using namespace carm::fit;
using namespace carm::fit::test;

namespace {

// n XA files in a fresh folder, each with the flip / rotation given (nullptr = absent).
std::vector<std::string> run_of(const std::string& dir,
                                const std::vector<std::pair<const char*, const char*>>& tags) {
  const std::string d = fresh_dir(dir);
  std::vector<std::string> files;
  for (std::size_t i = 0; i < tags.size(); ++i) {
    files.push_back(write_xa(d + "/view" + std::to_string(i) + ".dcm"));
    std::vector<TagEdit> edits;
    if (tags[i].first) edits.push_back({DCM_FieldOfViewHorizontalFlip, tags[i].first});
    if (tags[i].second) edits.push_back({DCM_FieldOfViewRotation, tags[i].second});
    if (!edits.empty()) edit_dicom(files.back(), edits);
  }
  return files;
}

std::string refusal(const std::vector<std::string>& files, const Readout* option = nullptr) {
  try {
    run_readout(files, option, nullptr);
  } catch (const ImageError& e) {
    return e.what();
  }
  return "accepted";
}

}  // namespace

TEST(RunReadout, TagsDecideWithoutTheOption) {
  EXPECT_EQ(run_readout(run_of("ro_none", {{nullptr, nullptr}, {nullptr, nullptr}}), nullptr, nullptr),
            Readout::Proper);
  EXPECT_EQ(run_readout(run_of("ro_yes", {{"YES", nullptr}, {"YES", "0"}}), nullptr, nullptr),
            Readout::MirroredU);
  EXPECT_EQ(run_readout(run_of("ro_no", {{"NO", "0"}, {"NO", nullptr}}), nullptr, nullptr),
            Readout::Proper);
  // a half turn is absorbed by the fit: the flip alone decides
  EXPECT_EQ(run_readout(run_of("ro_180", {{"NO", "180"}, {nullptr, "180"}}), nullptr, nullptr),
            Readout::Proper);
  EXPECT_EQ(run_readout(run_of("ro_yes180", {{"YES", "180"}, {"YES", "180"}}), nullptr, nullptr),
            Readout::MirroredU);
}

TEST(RunReadout, QuarterTurnAndBadFlipAreRefusedNamingTheTag) {
  for (const char* deg : {"90", "270", "45"}) {
    const auto files = run_of(std::string("ro_rot") + deg, {{"NO", "0"}, {"NO", deg}});
    const std::string e = refusal(files);
    EXPECT_NE(e.find(files[1] + ": (0018,7032) FieldOfViewRotation: \"" + deg + "\" deg"),
              std::string::npos) << e;
    EXPECT_NE(e.find("export the images unrotated"), std::string::npos) << e;
  }
  const auto files = run_of("ro_badflip", {{"MAYBE", nullptr}});
  const std::string e = refusal(files);
  EXPECT_NE(e.find(files[0] + ": (0018,7034) FieldOfViewHorizontalFlip: present but invalid: "
                              "\"MAYBE\" (expected YES or NO)"),
            std::string::npos) << e;
}

TEST(RunReadout, DisagreeingFilesAreRefusedNamingTheFirstOfEach) {
  const auto files = run_of("ro_mixed", {{"NO", nullptr}, {"YES", nullptr}, {nullptr, nullptr},
                                         {"YES", nullptr}});
  const std::string e = refusal(files);
  EXPECT_EQ(e.rfind("the images of this run disagree on the detector read-out: ", 0), 0u) << e;
  EXPECT_NE(e.find("proper in 2 (first " + files[0] + " ((0018,7034) FieldOfViewHorizontalFlip NO))"),
            std::string::npos) << e;
  EXPECT_NE(e.find("mirrored-u in 2 (first " + files[1] + " ((0018,7034) FieldOfViewHorizontalFlip YES))"),
            std::string::npos) << e;
  EXPECT_NE(e.find("--readout"), std::string::npos) << e;
}

TEST(RunReadout, OptionBeatsTheTagsWithANote) {
  const auto files = run_of("ro_option", {{"YES", nullptr}, {"YES", "90"}});
  const Readout proper = Readout::Proper, mv = Readout::MirroredV;
  std::vector<std::string> notes;
  EXPECT_EQ(run_readout(files, &proper, &notes), Readout::Proper);
  ASSERT_EQ(notes.size(), 2u);  // the quarter turn ignored, and the disagreement
  EXPECT_NE(notes[0].find("(0018,7032) FieldOfViewRotation"), std::string::npos) << notes[0];
  EXPECT_NE(notes[1].find("--readout proper overrides the images' tags, which say: mirrored-u in 1"),
            std::string::npos) << notes[1];
  notes.clear();
  EXPECT_EQ(run_readout(run_of("ro_option_agree", {{"NO", nullptr}}), &proper, &notes),
            Readout::Proper);
  EXPECT_TRUE(notes.empty());
  EXPECT_EQ(run_readout(run_of("ro_option_v", {{nullptr, nullptr}}), &mv, &notes),
            Readout::MirroredV);
  EXPECT_TRUE(notes.empty());  // absent tags read as proper, but they declare nothing to override
  // A tagged proper file beside an untagged one: the tag is overridden, and the note says so.
  EXPECT_EQ(
      run_readout(run_of("ro_option_v_tagged", {{nullptr, nullptr}, {"NO", nullptr}}), &mv, &notes),
      Readout::MirroredV);
  ASSERT_EQ(notes.size(), 1u);
  EXPECT_NE(
      notes[0].find("--readout mirrored-v overrides the images' tags, which say: proper in 2"),
      std::string::npos)
      << notes[0];
}

TEST(RunReadout, FilesWithoutTagsDeclareNothing) {
  const std::string d = fresh_dir("ro_png");
  const std::string png = d + "/a.png";
  ASSERT_TRUE(cv::imwrite(png, cv::Mat(8, 8, CV_8U, cv::Scalar(7))));
  const auto dcm = run_of("ro_png_dcm", {{"YES", nullptr}});
  EXPECT_EQ(run_readout({png}, nullptr, nullptr), Readout::Proper);
  EXPECT_EQ(run_readout({png, dcm[0]}, nullptr, nullptr), Readout::MirroredU);
}
