// The checks the dataset reader makes from the file alone (check_dataset_physics and the
// blob's limits): each case is refused naming the file and the field, with the likely cause,
// or warned about by view; the datasets just inside each limit still read.
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "dataset/dataset.hpp"
#include "dataset/physical_ranges.hpp"
#include "dataset_test_doc.hpp"
#include "util/blob_limits.hpp"

namespace carm::fit {
namespace {
using namespace test;

// The DatasetError of reading `doc`, checked to name the file and every one of `parts`.
void expect_refused(const Json& doc, const std::string& name,
                    std::initializer_list<const char*> parts) {
  std::string path;
  const std::string msg = error_of(print(doc.get()), name, &path);
  expect_names(msg, path, parts);
}

bool has_warning(const Dataset& d, std::initializer_list<const char*> parts) {
  for (const std::string& w : d.warnings) {
    bool all = w.rfind(d.path + ": ", 0) == 0;
    for (const char* p : parts) all = all && w.find(p) != std::string::npos;
    if (all) return true;
  }
  return false;
}

TEST(DatasetPhysics, AlphaOutsideTheRangeIsRefusedByField) {
  for (double a : {1e308, 1e6, -186.0, 400.0}) {
    Json doc = base_doc();
    set_view_number(doc.get(), 2, "alpha_deg", a);
    expect_refused(doc, "alpha_range",
                   {"views[2].alpha_deg: ", "outside the C-arm's range [-185, 185]", "degrees"});
  }
  Json doc = base_doc();
  set_view_number(doc.get(), 2, "alpha_deg", -185);  // the edge itself is inside
  EXPECT_EQ(read_text(print(doc.get()), "alpha_edge").views[2].alpha_deg, -185);
}

TEST(DatasetPhysics, BetaOutsideTheRangeIsRefusedByField) {
  Json doc = base_doc();  // betas 0, -5, -10: not in 0..360, so 200 is not unwrapped
  set_view_number(doc.get(), 3, "beta_deg", 200);
  expect_refused(doc, "beta_range", {"views[3].beta_deg: 200 deg", "[-95, 95]"});
  // With every other beta in 0..360 it unwraps to -160, still outside: both values named.
  Json wrapped = base_doc();
  for (int j = 0; j < 3; ++j) set_view_number(wrapped.get(), j, "beta_deg", 5.0 * j);
  set_view_number(wrapped.get(), 3, "beta_deg", 200);
  expect_refused(wrapped, "beta_range_wrapped", {"views[3].beta_deg: 200 (unwrapped to -160)"});
}

TEST(DatasetPhysics, WrappedAlphaIsUnwrappedWithAWarning) {
  Json doc = base_doc();  // alphas 0, 10, 20, 30
  set_view_number(doc.get(), 1, "alpha_deg", 350);
  set_view_number(doc.get(), 3, "alpha_deg", 200);
  const Dataset d = read_text(print(doc.get()), "wrapped");
  EXPECT_EQ(d.views[0].alpha_deg, 0);
  EXPECT_EQ(d.views[1].alpha_deg, -10);
  EXPECT_EQ(d.views[2].alpha_deg, 20);
  EXPECT_EQ(d.views[3].alpha_deg, -160);
  EXPECT_TRUE(
      has_warning(d, {"views[1].alpha_deg, views[3].alpha_deg: ", "0..360", "(-180, 180]"}));
  // Signed angles (base_doc) are left alone, without the warning.
  const Dataset e = read_text(print(base_doc().get()), "signed");
  EXPECT_EQ(e.views[3].alpha_deg, 30);
  EXPECT_FALSE(has_warning(e, {"0..360"}));
}

// An RAO-only run in 0..360 (every alpha above 180): unwrapping shifts the whole set, so its
// spread stays the same; it is still one sweep and must unwrap, not be refused as cut.
TEST(DatasetPhysics, WrappedSetAllAbove180IsUnwrapped) {
  Json doc = base_doc();
  const double alphas[] = {300, 330, 350, 340};
  for (int j = 0; j < 4; ++j) set_view_number(doc.get(), j, "alpha_deg", alphas[j]);
  const Dataset d = read_text(print(doc.get()), "wrapped_rao");
  EXPECT_EQ(d.views[0].alpha_deg, -60);
  EXPECT_EQ(d.views[2].alpha_deg, -10);
  EXPECT_TRUE(has_warning(d, {"views[0].alpha_deg, ", "0..360"}));
}

TEST(DatasetPhysics, WrappedBetaIsUnwrappedWithAWarning) {
  Json doc = base_doc();
  set_view_number(doc.get(), 1, "beta_deg", 5);
  set_view_number(doc.get(), 2, "beta_deg", 350);
  set_view_number(doc.get(), 3, "beta_deg", 10);
  const Dataset d = read_text(print(doc.get()), "wrapped_beta");
  EXPECT_EQ(d.views[2].beta_deg, -10);
  EXPECT_EQ(d.views[3].beta_deg, 10);
  EXPECT_TRUE(has_warning(d, {"views[2].beta_deg: ", "0..360"}));
}

TEST(DatasetPhysics, AnglesInRadiansAreRefused) {
  Json doc = base_doc();
  for (int j = 0; j < 4; ++j) {
    set_view_number(doc.get(), j, "alpha_deg", 0.1745 * j);
    set_view_number(doc.get(), j, "beta_deg", -0.0873 * j);
  }
  expect_refused(
      doc, "radians",
      {"views: ", "looks like radians; give degrees (multiply by 57.2958)", "views[3].alpha_deg"});
  // Small angles without spread (a focal series of motion views at (1, 0)) are not radians.
  Json still = base_doc();
  for (int j = 0; j < 4; ++j) {
    set_view_number(still.get(), j, "alpha_deg", 1);
    set_view_number(still.get(), j, "beta_deg", 0);
    set_view_number(still.get(), j, "sid_mm", 900 + 100 * j);
  }
  EXPECT_NO_THROW(read_text(print(still.get()), "small_angles"));
}

// Small angles that cannot be radians of a sweep: plate-on-detector views (their angles do
// not move the image) with a console's read-out jitter, and one motion orientation whose
// read-out jitters by 0.2 deg (radians would be an 11 deg sweep; the fit-side check judges
// that from the images).
TEST(DatasetPhysics, SmallAngleJitterIsNotRadians) {
  Json plate = base_doc();
  for (int j = 0; j < 4; ++j) {
    set_view_number(plate.get(), j, "alpha_deg", 0);
    set_view_number(plate.get(), j, "beta_deg", j == 0 ? 0 : 0.1 * j);
    set_view_number(plate.get(), j, "sid_mm", 900 + 100 * j);
    if (j > 0)
      cJSON_ReplaceItemInObject(view(plate.get(), j), "setup",
                                cJSON_CreateString("plate-on-detector"));
  }
  EXPECT_NO_THROW(read_text(print(plate.get()), "plate_jitter"));
  Json still = base_doc();
  for (int j = 0; j < 4; ++j) {
    set_view_number(still.get(), j, "alpha_deg", 2.0 + 0.1 * (j % 3));
    set_view_number(still.get(), j, "beta_deg", 1);
    set_view_number(still.get(), j, "sid_mm", 900 + 100 * j);
  }
  EXPECT_NO_THROW(read_text(print(still.get()), "m1_jitter"));
}

TEST(DatasetPhysics, EveryMotionViewAtOnePoseIsRefused) {
  Json doc = base_doc();
  for (int j = 0; j < 4; ++j) {
    set_view_number(doc.get(), j, "alpha_deg", 0);
    set_view_number(doc.get(), j, "beta_deg", 0);
    set_view_number(doc.get(), j, "sid_mm", j < 2 ? 1000 : 900 + 100 * j);
  }
  expect_refused(doc, "one_pose",
                 {"views: ", "views[0] and views[1]",
                  "every motion view has the same angles; were the angles recorded?"});
  // At one pose but every SID different: a focal series, accepted.
  set_view_number(doc.get(), 1, "sid_mm", 950);
  EXPECT_NO_THROW(read_text(print(doc.get()), "one_pose_focal"));
  // Plate-on-detector views stand at one pose by design.
  Json plate = base_doc();
  for (int j = 1; j < 4; ++j) {
    set_view_number(plate.get(), j, "alpha_deg", 0);
    set_view_number(plate.get(), j, "beta_deg", 0);
    cJSON_ReplaceItemInObject(view(plate.get(), j), "setup",
                              cJSON_CreateString("plate-on-detector"));
  }
  EXPECT_NO_THROW(read_text(print(plate.get()), "plate_pose"));
}

TEST(DatasetPhysics, SidOutsideTheRangeNamesTheViewAndTheUnit) {
  const struct {
    double sid;
    const char* hint;
  } cases[] = {{100, "in cm? that is 1000 mm"}, {1.0, "in m? that is 1000 mm"},
               {5000, "give the SID in mm"},    {0, "give the SID in mm"},
               {-1000, "give the SID in mm"},   {299, "outside [300, 2000] mm"}};
  for (const auto& c : cases) {
    Json doc = base_doc();
    set_view_number(doc.get(), 2, "sid_mm", c.sid);
    expect_refused(doc, "sid", {"views[2].sid_mm: ", "outside [300, 2000] mm", c.hint});
  }
}

TEST(DatasetPhysics, PixelPitchOutsideTheRangeIsRefused) {
  const struct {
    double pitch;
    const char* hint;
  } cases[] = {{150, "in micrometres? that is 0.15 mm"},
               {0.0002, "in m? that is 0.2 mm"},
               {3.0, "give the detector pixel pitch in mm"},
               {0.04, "[0.05, 2] mm"}};
  for (const auto& c : cases) {
    Json doc = base_doc();
    cJSON_ReplaceItemInObject(cJSON_GetObjectItem(doc.get(), "image"), "pixel_spacing_mm",
                              cJSON_CreateNumber(c.pitch));
    expect_refused(doc, "pitch", {"image.pixel_spacing_mm: ", c.hint});
  }
}

cJSON* phantom_points(cJSON* doc) {
  return cJSON_GetObjectItem(cJSON_GetObjectItem(doc, "phantom"), "points");
}

TEST(DatasetPhysics, PhantomCoordinateBeyondTheRangeIsRefusedByField) {
  for (double x : {1e300, -5001.0}) {
    Json doc = base_doc();
    cJSON_ReplaceItemInArray(cJSON_GetArrayItem(phantom_points(doc.get()), 4), 1,
                             cJSON_CreateNumber(x));
    expect_refused(doc, "phantom_big",
                   {"phantom.points[4][1]: ", "+-5000 mm", "give the phantom's points in mm"});
  }
}

// The 3 x 3 grid of base_doc with pitch `pitch` mm.
Json grid_doc(double pitch) {
  Json doc = base_doc();
  cJSON* pts = phantom_points(doc.get());
  for (int id = 0; id < 9; ++id) {
    cJSON* p = cJSON_GetArrayItem(pts, id);
    cJSON_ReplaceItemInArray(p, 1, cJSON_CreateNumber(pitch * (id % 3)));
    cJSON_ReplaceItemInArray(p, 2, cJSON_CreateNumber(pitch * (id / 3)));
  }
  return doc;
}

TEST(DatasetPhysics, PhantomInMetresIsRefused) {
  for (double pitch : {0.01, 0.75, 0.0}) {  // metres; 1.5 mm across 9 points; all on one spot
    expect_refused(grid_doc(pitch), "phantom_m",
                   {"phantom.points: ", "phantom in metres? give mm"});
  }
  EXPECT_NO_THROW(read_text(print(grid_doc(1.0).get()), "phantom_mm"));  // 2 mm across: allowed
}

TEST(DatasetPhysics, DuplicateViewIsWarnedByIndex) {
  Json doc = base_doc();
  cJSON_ReplaceItemInArray(cJSON_GetObjectItem(doc.get(), "views"), 3,
                           cJSON_Duplicate(view(doc.get(), 1), true));
  const Dataset d = read_text(print(doc.get()), "dup_view");
  EXPECT_TRUE(has_warning(d, {"views[3]: ", "the same view as views[1]", "counts twice"}));
  // One point moved: not the same view.
  cJSON_ReplaceItemInArray(view_point(doc.get(), 3, 4), 1, cJSON_CreateNumber(33.5));
  const Dataset e = read_text(print(doc.get()), "dup_view_moved");
  EXPECT_FALSE(has_warning(e, {"the same view"}));
}

TEST(DatasetPhysics, BlobStringLimitsAreCheckedAtRead) {
  ASSERT_EQ(kBlobMaxStringBytes, 255u);
  Json doc = base_doc();
  cJSON_ReplaceItemInObject(doc.get(), "device", cJSON_CreateString(std::string(255, 'd').c_str()));
  EXPECT_EQ(read_text(print(doc.get()), "device_255").device.size(), 255u);
  cJSON_ReplaceItemInObject(doc.get(), "device", cJSON_CreateString(std::string(300, 'd').c_str()));
  expect_refused(doc, "device_300", {"device: 300 bytes", "255", "kBlobMaxStringBytes"});
  Json name = base_doc();
  cJSON_ReplaceItemInObject(cJSON_GetObjectItem(name.get(), "phantom"), "name",
                            cJSON_CreateString(std::string(256, 'n').c_str()));
  expect_refused(name, "name_256", {"phantom.name: 256 bytes", "kBlobMaxStringBytes"});
  // Invalid UTF-8 (a lone continuation byte) in the device: the blob could not hold it.
  std::string text = print(base_doc().get());
  text.replace(text.find("\"test\""), 6, "\"te\x80st\"");
  std::string path;
  expect_names(error_of(text, "device_utf8", &path), path, {"device: invalid UTF-8"});
}

TEST(DatasetPhysics, BlobImageSizeLimitIsCheckedAtRead) {
  for (const char* side : {"width", "height"}) {
    Json doc = base_doc();
    cJSON_ReplaceItemInObject(cJSON_GetObjectItem(doc.get(), "image"), side,
                              cJSON_CreateNumber(70000));
    const std::string field = std::string("image.") + side + ": 70000 px";
    expect_refused(doc, "image_side", {field.c_str(), "limit of 65535 px"});
  }
}

// A sweep through 180 (28..223 deg, as a rotational run's table gives it) is not "wrapped":
// unwrapping would cut it in two. It is refused by the range check, which says so.
TEST(DatasetPhysics, ASweepThatUnwrappingWouldCutIsRefused) {
  Json doc = base_doc();
  const double alphas[] = {223, 150, 80, 28};
  for (int j = 0; j < 4; ++j) set_view_number(doc.get(), j, "alpha_deg", alphas[j]);
  expect_refused(doc, "cut_sweep", {"views[0].alpha_deg: 223 deg", "do not unwrap into one sweep"});
}

TEST(DatasetPhysics, BlobViewLimitIsCheckedAtRead) {
  Json doc = base_doc();
  cJSON* views = cJSON_GetObjectItem(doc.get(), "views");
  while (cJSON_GetArraySize(views) < static_cast<int>(kBlobMaxViews) + 1)
    cJSON_AddItemToArray(views, cJSON_Duplicate(view(doc.get(), 0), true));
  expect_refused(doc, "views_1025", {"views: 1025 views", "1024", "kBlobMaxViews"});
}

// The same checks on a Dataset built in memory (carm-fit on a folder of images): no phantom
// and no points yet, so only the view checks run.
TEST(DatasetPhysics, CheckOnADatasetBuiltInMemory) {
  Dataset d;
  d.path = "images/";
  for (double a : {0.0, 90.0, 270.0}) {
    DatasetView v;
    v.alpha_deg = a;
    v.sid_mm = 1000;
    d.views.push_back(v);
  }
  check_dataset_physics(d);
  EXPECT_EQ(d.views[2].alpha_deg, -90);
  ASSERT_EQ(d.warnings.size(), 1u);
  EXPECT_EQ(d.warnings[0].rfind("images/: views[2].alpha_deg: ", 0), 0u) << d.warnings[0];
  d.views[1].sid_mm = 100;
  EXPECT_THROW(check_dataset_physics(d), DatasetError);
}

}  // namespace
}  // namespace carm::fit
