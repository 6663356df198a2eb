// read_dataset / write_dataset: one test per error kind (the message must name the file, the
// view index and the field), the warnings, and the exact write -> read round trip.
#include "dataset/dataset.hpp"

#include <cjson/cJSON.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <memory>
#include <sstream>
#include <string>

#include "dataset_test_doc.hpp"
#include "sim/sim.hpp"
#include "util/sha256.hpp"

namespace carm::fit {
namespace {
using namespace test;

TEST(DatasetRead, BaseDocumentIsValid) {
  const std::string path = temp_path("base.json");
  write_file(path, print(base_doc().get()));
  const Dataset d = read_dataset(path);
  std::remove(path.c_str());
  EXPECT_EQ(d.width, 100);
  EXPECT_EQ(d.height, 80);
  EXPECT_EQ(d.pixel_spacing_mm, 0.2);
  ASSERT_EQ(d.phantom.size(), 9u);
  EXPECT_EQ(d.phantom.at(5), Eigen::Vector3d(20, 10, 0));
  ASSERT_EQ(d.views.size(), 4u);
  EXPECT_EQ(d.views[2].alpha_deg, 20.0);
  EXPECT_EQ(d.views[2].beta_deg, -10.0);
  EXPECT_EQ(d.views[3].points[4].u, 28.0);
  EXPECT_EQ(d.phantom_name, "grid3");
  EXPECT_EQ(d.device, "test");
  EXPECT_EQ(d.path, path);
  // 9 points is "few" (< 20): one warning per view, naming it.
  ASSERT_EQ(d.warnings.size(), 4u);
  EXPECT_NE(d.warnings[1].find("views[1].points"), std::string::npos) << d.warnings[1];
}

TEST(DatasetRead, MissingKey) {
  Json doc = base_doc();
  cJSON_DeleteItemFromObject(view(doc.get(), 2), "sid_mm");
  std::string path;
  const std::string msg = error_of(print(doc.get()), "missing", &path);
  expect_names(msg, path, {"views[2]", "sid_mm", "missing"});
}

TEST(DatasetRead, WrongType) {
  Json doc = base_doc();
  cJSON_ReplaceItemInObject(view(doc.get(), 1), "alpha_deg", cJSON_CreateString("ten"));
  std::string path;
  const std::string msg = error_of(print(doc.get()), "type", &path);
  expect_names(msg, path, {"views[1]", "alpha_deg", "expected a number", "a string"});
}

TEST(DatasetRead, NonFiniteNumber) {
  Json doc = base_doc();
  cJSON_ReplaceItemInObject(view(doc.get(), 3), "beta_deg", cJSON_CreateNumber(12345.0));
  std::string text = print(doc.get());
  const std::size_t at = text.find("12345");
  ASSERT_NE(at, std::string::npos);
  text.replace(at, 5, "1e999");  // JSON has no literal for infinity; this overflows to it
  std::string path;
  const std::string msg = error_of(text, "nonfinite", &path);
  expect_names(msg, path, {"views[3]", "beta_deg", "finite"});
}

TEST(DatasetRead, UnknownPointId) {
  Json doc = base_doc();
  cJSON_ReplaceItemInArray(view_point(doc.get(), 3, 4), 0, cJSON_CreateNumber(999));
  std::string path;
  const std::string msg = error_of(print(doc.get()), "unknown_id", &path);
  expect_names(msg, path, {"views[3]", "points[4]", "unknown point id 999"});
}

TEST(DatasetRead, DuplicateIdInView) {
  Json doc = base_doc();
  cJSON_ReplaceItemInArray(view_point(doc.get(), 1, 6), 0, cJSON_CreateNumber(2));
  std::string path;
  const std::string msg = error_of(print(doc.get()), "dup", &path);
  expect_names(msg, path, {"views[1]", "points[6]", "duplicate point id 2"});
}

TEST(DatasetRead, PointOutsideImage) {
  // v = 79.6 is beyond the last row's far edge (height 80: v <= 79.5).
  Json doc = base_doc();
  cJSON_ReplaceItemInArray(view_point(doc.get(), 2, 7), 2, cJSON_CreateNumber(79.6));
  std::string path;
  const std::string msg = error_of(print(doc.get()), "outside", &path);
  expect_names(msg, path, {"views[2]", "points[7]", "outside the image"});
  // The edges themselves are inside.
  Json ok = base_doc();
  cJSON_ReplaceItemInArray(view_point(ok.get(), 2, 7), 2, cJSON_CreateNumber(79.5));
  cJSON_ReplaceItemInArray(view_point(ok.get(), 2, 7), 1, cJSON_CreateNumber(-0.5));
  const std::string okpath = temp_path("edge.json");
  write_file(okpath, print(ok.get()));
  EXPECT_NO_THROW(read_dataset(okpath));
  std::remove(okpath.c_str());
}

TEST(DatasetRead, TooFewPoints) {
  Json doc = base_doc();
  cJSON* pts = cJSON_GetObjectItem(view(doc.get(), 1), "points");
  for (int i = 0; i < 4; ++i) cJSON_DeleteItemFromArray(pts, 0);  // 5 left
  std::string path;
  const std::string msg = error_of(print(doc.get()), "few", &path);
  expect_names(msg, path, {"views[1]", "points", "only 5 points", "at least 6"});
}

TEST(DatasetRead, WrongFormat) {
  Json doc = base_doc();
  cJSON_ReplaceItemInObject(doc.get(), "format", cJSON_CreateString("carm-blob"));
  std::string path;
  const std::string msg = error_of(print(doc.get()), "format", &path);
  expect_names(msg, path, {"format", "carm-dataset", "carm-blob"});
}

TEST(DatasetRead, WrongVersion) {
  Json doc = base_doc();
  cJSON_ReplaceItemInObject(doc.get(), "version", cJSON_CreateNumber(2));
  std::string path;
  const std::string msg = error_of(print(doc.get()), "version", &path);
  expect_names(msg, path, {"version", "2", "not supported"});
}

TEST(DatasetRead, UnknownSetup) {
  Json doc = base_doc();
  cJSON_ReplaceItemInObject(view(doc.get(), 0), "setup", cJSON_CreateString("plate"));
  std::string path;
  const std::string msg = error_of(print(doc.get()), "setup", &path);
  expect_names(msg, path, {"views[0]", "setup", "plate-on-detector"});
}

TEST(DatasetRead, BadPointShapeAndTopLevel) {
  Json doc = base_doc();
  cJSON_ReplaceItemInArray(cJSON_GetObjectItem(view(doc.get(), 2), "points"), 3,
                           cJSON_CreateString("x"));
  std::string path;
  std::string msg = error_of(print(doc.get()), "shape", &path);
  expect_names(msg, path, {"views[2]", "points[3]", "expected an array"});

  Json doc2 = base_doc();
  cJSON_DeleteItemFromObject(cJSON_GetObjectItem(doc2.get(), "image"), "width");
  msg = error_of(print(doc2.get()), "width", &path);
  expect_names(msg, path, {"image.width", "missing"});
}

TEST(DatasetRead, DuplicateKey) {
  Json doc = base_doc();
  cJSON_AddNumberToObject(view(doc.get(), 2), "sid_mm", 1100);  // a second "sid_mm"
  std::string path;
  const std::string msg = error_of(print(doc.get()), "dupkey", &path);
  expect_names(msg, path, {"views[2]", "sid_mm", "twice"});
}

TEST(DatasetRead, InvalidJsonNamesLine) {
  std::string text = print(base_doc().get());
  const std::size_t at = text.find("\"device\"");
  ASSERT_NE(at, std::string::npos);
  text.insert(at, "@");
  std::size_t line = 1;
  for (std::size_t i = 0; i < at; ++i) line += text[i] == '\n';
  std::string path;
  const std::string msg = error_of(text, "json", &path);
  expect_names(msg, path, {"expected a key in double quotes"});
  const std::size_t column = at - text.rfind('\n', at);  // from 1, in bytes
  EXPECT_NE(msg.find("line " + std::to_string(line) + ", column " + std::to_string(column)),
            std::string::npos) << msg;
}

TEST(DatasetRead, MissingFile) {
  const std::string path = temp_path("does_not_exist.json");
  try {
    read_dataset(path);
    FAIL() << "no error";
  } catch (const DatasetError& e) {
    expect_names(e.what(), path, {"cannot open"});
  }
}

TEST(DatasetRead, UnknownKeysWarnAndAreIgnored) {
  Json doc = base_doc();
  cJSON_AddStringToObject(doc.get(), "comment", "hello");
  cJSON_AddNumberToObject(view(doc.get(), 2), "exposure_ms", 7);
  cJSON_AddStringToObject(view(doc.get(), 1), "image", "img/view1.png");
  const std::string path = temp_path("unknown.json");
  write_file(path, print(doc.get()));
  const Dataset d = read_dataset(path);
  std::remove(path.c_str());
  EXPECT_EQ(d.views[1].image, "img/view1.png");
  int hits = 0;
  for (const std::string& w : d.warnings) {
    if (w.find("\"comment\"") != std::string::npos) ++hits;
    if (w.find("views[2]") != std::string::npos && w.find("\"exposure_ms\"") != std::string::npos)
      ++hits;
  }
  EXPECT_EQ(hits, 2);
}

TEST(DatasetRead, EveryTruncationIsAnError) {
  // Every cut of a valid file must be rejected cleanly (never accepted, never a crash).
  std::unique_ptr<char, decltype(&cJSON_free)> compact(cJSON_PrintUnformatted(base_doc().get()),
                                                       &cJSON_free);
  const std::string text = compact.get();
  const std::size_t last = text.find_last_of('}');
  ASSERT_NE(last, std::string::npos);
  const std::string path = temp_path("trunc.json");
  int errors = 0, cuts = 0;
  // Every cut in the header, then every 5th byte (each cut is a file write: keep it short).
  for (std::size_t n = 0; n <= last; n += n < 120 ? 1 : 5) {
    ++cuts;
    write_file(path, text.substr(0, n));
    try {
      read_dataset(path);
    } catch (const DatasetError& e) {
      errors += std::string(e.what()).find(path) != std::string::npos;
    }
  }
  std::remove(path.c_str());
  EXPECT_EQ(errors, cuts);
  EXPECT_GT(cuts, 200);
}

bool same_bits(double a, double b) {
  return std::memcmp(&a, &b, sizeof a) == 0;
}

TEST(DatasetRead, DewarpedFlagDefaultsFalseAndRoundTrips) {
  Json doc = base_doc();
  std::string path = temp_path("dewarped.json");
  write_file(path, print(doc.get()));
  Dataset d = read_dataset(path);
  EXPECT_FALSE(d.dewarped);
  d.dewarped = true;
  write_dataset(d, path);
  EXPECT_TRUE(read_dataset(path).dewarped);
  d.dewarped = false;
  write_dataset(d, path);
  EXPECT_FALSE(read_dataset(path).dewarped);
  std::remove(path.c_str());
  // Not a boolean: refused by name.
  cJSON_AddStringToObject(doc.get(), "dewarped", "yes");
  const std::string msg = error_of(print(doc.get()), "dewarped_type", &path);
  expect_names(msg, path, {"dewarped", "true or false"});
}

// image.readout: proper by default and not written then; each mirrored value round-trips;
// anything else is refused naming the field and the allowed values.
TEST(DatasetRead, ReadoutDefaultsProperRoundTripsAndIsChecked) {
  Json doc = base_doc();
  std::string path = temp_path("readout.json");
  write_file(path, print(doc.get()));
  Dataset d = read_dataset(path);
  EXPECT_EQ(d.readout, Readout::Proper);
  EXPECT_EQ(dataset_to_json(d, path).find("readout"), std::string::npos);
  for (Readout r : {Readout::MirroredU, Readout::MirroredV, Readout::Proper}) {
    d.readout = r;
    write_dataset(d, path);
    EXPECT_EQ(read_dataset(path).readout, r) << readout_name(r);
  }
  std::remove(path.c_str());
  cJSON_AddStringToObject(cJSON_GetObjectItem(doc.get(), "image"), "readout", "flipped");
  std::string msg = error_of(print(doc.get()), "readout_value", &path);
  expect_names(msg, path, {"image.readout", "\"flipped\"", "\"proper\"", "\"mirrored-u\"",
                           "\"mirrored-v\""});
  cJSON_ReplaceItemInObject(cJSON_GetObjectItem(doc.get(), "image"), "readout",
                            cJSON_CreateNumber(1));
  msg = error_of(print(doc.get()), "readout_type", &path);
  expect_names(msg, path, {"image.readout"});
}

// in_proper_frame: u' = W - 1 - u (v' = H - 1 - v), the view's other coordinate and
// everything else unchanged; the read-out recorded in flipped_from.
TEST(DatasetRead, InProperFrameFlipsThePoints) {
  const std::string path = temp_path("proper_frame.json");
  write_file(path, print(base_doc().get()));
  Dataset d = read_dataset(path);
  std::remove(path.c_str());
  const Dataset same = in_proper_frame(d);
  EXPECT_EQ(same.flipped_from, Readout::Proper);
  EXPECT_EQ(same.views[3].points[4].u, d.views[3].points[4].u);
  for (Readout r : {Readout::MirroredU, Readout::MirroredV}) {
    d.readout = r;
    const Dataset p = in_proper_frame(d);
    EXPECT_EQ(p.readout, Readout::Proper);
    EXPECT_EQ(p.flipped_from, r);
    for (std::size_t j = 0; j < d.views.size(); ++j)
      for (std::size_t k = 0; k < d.views[j].points.size(); ++k) {
        const ImagePoint &a = d.views[j].points[k], &b = p.views[j].points[k];
        EXPECT_EQ(b.id, a.id);
        EXPECT_EQ(b.u, r == Readout::MirroredU ? 99.0 - a.u : a.u);  // width 100
        EXPECT_EQ(b.v, r == Readout::MirroredV ? 79.0 - a.v : a.v);  // height 80
      }
  }
}

// The per-view record of a plate dewarp (carm-detect --dewarp-plate) round-trips, and a
// bad one is refused by field.
TEST(DatasetRead, PlateDewarpRecordRoundTripsAndIsChecked) {
  const std::string path = temp_path("plate_dewarp.json");
  write_file(path, print(base_doc().get()));
  Dataset d = read_dataset(path);
  d.dewarped = true;
  d.views[0].dewarp = {"plate", "plate.json", "plates/view 0.png", 6, 0.04338510046383466, 2882};
  write_dataset(d, path);
  const Dataset r = read_dataset(path);
  const ViewDewarp& w = r.views[0].dewarp;
  EXPECT_EQ(w.method, "plate");
  EXPECT_EQ(w.plate, "plate.json");
  EXPECT_EQ(w.plate_image, "plates/view 0.png");
  EXPECT_EQ(w.degree, 6);
  EXPECT_EQ(w.cv_rms_px, 0.04338510046383466);
  EXPECT_EQ(w.plate_points, 2882);
  for (const std::string& warning : r.warnings)  // no "unknown key" about the record
    EXPECT_EQ(warning.find("unknown key"), std::string::npos) << warning;
  ASSERT_GT(r.views.size(), 1u);
  EXPECT_TRUE(r.views[1].dewarp.method.empty());
  std::remove(path.c_str());
  Json doc = base_doc();
  cJSON* view = cJSON_GetArrayItem(cJSON_GetObjectItem(doc.get(), "views"), 0);
  cJSON* dw = cJSON_AddObjectToObject(view, "dewarp");
  cJSON_AddStringToObject(dw, "method", "plate");
  cJSON_AddStringToObject(dw, "plate", "p.json");
  cJSON_AddStringToObject(dw, "plate_image", "p.png");
  cJSON_AddNumberToObject(dw, "degree", 1);
  cJSON_AddNumberToObject(dw, "cv_rms_px", 0.05);
  cJSON_AddNumberToObject(dw, "plate_points", 100);
  std::string bad_path;
  const std::string msg = error_of(print(doc.get()), "plate_dewarp_degree", &bad_path);
  expect_names(msg, bad_path, {"views[0].dewarp.degree", "2..12"});
}

TEST(DatasetWrite, RoundTripIsExact) {
  SimOptions opt;
  opt.noise_px = 0.3;  // noisy values have all 17 digits
  opt.sids = {1000.0};
  opt.plate_series = true;
  Dataset d = simulate(random_carm(11), opt);
  d.views[3].image = "dir/im\"age \\3.png";
  d.device = "dev\tice \xc3\xa9";
  const std::string path = temp_path("roundtrip.json");
  write_dataset(d, path);
  const Dataset e = read_dataset(path);
  std::remove(path.c_str());
  EXPECT_TRUE(e.warnings.empty()) << e.warnings.front();
  EXPECT_EQ(e.width, d.width);
  EXPECT_EQ(e.height, d.height);
  EXPECT_TRUE(same_bits(e.pixel_spacing_mm, d.pixel_spacing_mm));
  EXPECT_EQ(e.device, d.device);
  EXPECT_EQ(e.phantom_name, d.phantom_name);
  ASSERT_EQ(e.phantom.size(), d.phantom.size());
  for (const auto& [id, X] : d.phantom)
    for (int c = 0; c < 3; ++c) EXPECT_TRUE(same_bits(e.phantom.at(id)[c], X[c]));
  ASSERT_EQ(e.views.size(), d.views.size());
  std::size_t n = 0;
  for (std::size_t j = 0; j < d.views.size(); ++j) {
    const DatasetView &a = d.views[j], &b = e.views[j];
    EXPECT_TRUE(same_bits(a.alpha_deg, b.alpha_deg) && same_bits(a.beta_deg, b.beta_deg) &&
                same_bits(a.sid_mm, b.sid_mm));
    EXPECT_EQ(a.setup, b.setup);
    EXPECT_EQ(a.image, b.image);
    ASSERT_EQ(a.points.size(), b.points.size());
    for (std::size_t k = 0; k < a.points.size(); ++k) {
      EXPECT_EQ(a.points[k].id, b.points[k].id);
      n += same_bits(a.points[k].u, b.points[k].u) && same_bits(a.points[k].v, b.points[k].v);
    }
  }
  std::size_t total = 0;
  for (const DatasetView& v : d.views) total += v.points.size();
  EXPECT_EQ(n, total);
  EXPECT_EQ(e.views.back().setup, Setup::PlateOnDetector);
}

// The writer lays the file out itself but writes its strings with util/json_write.hpp's
// string_literal, as every other carm JSON file escapes them. Expected: the escapes of RFC 8259
// written out here by hand, and the reader getting every byte back.
TEST(DatasetWrite, StringsAreEscapedAsJsonAndReadBackExactly) {
  SimOptions opt;
  opt.orientations = {{0, 0}, {10, 0}, {0, 10}};
  Dataset d = simulate(default_carm(), opt);
  std::string every;  // every byte 0x01 .. 0x7f, then UTF-8
  for (int c = 1; c < 0x80; ++c) every.push_back(static_cast<char>(c));
  every += "\xc3\xa9";
  d.device = every;
  d.phantom_name = "board \b\f\"\\/";
  d.views[1].image = "dir/a\nb.png";
  const std::string text = dataset_to_json(d, "escapes.json");
  EXPECT_NE(text.find(R"("device": "\u0001\u0002\u0003\u0004\u0005\u0006\u0007\b\t\n\u000b\f\r)"
                      R"(\u000e)"),
            std::string::npos)
      << text.substr(0, 400);
  EXPECT_NE(text.find(R"(\u001f !\"#$%&'()*+,-./0123456789)"), std::string::npos);
  EXPECT_NE(text.find("XYZ[\\\\]^_`abc"), std::string::npos);
  EXPECT_NE(text.find("xyz{|}~\x7f\xc3\xa9\""), std::string::npos);
  EXPECT_NE(text.find(R"("name": "board \b\f\"\\/")"), std::string::npos);
  EXPECT_NE(text.find(R"("image": "dir/a\nb.png")"), std::string::npos);

  const std::string path = temp_path("escapes.json");
  write_dataset(d, path);
  const Dataset e = read_dataset(path);
  std::remove(path.c_str());
  EXPECT_EQ(e.device, every);
  EXPECT_EQ(e.phantom_name, d.phantom_name);
  EXPECT_EQ(e.views[1].image, d.views[1].image);
}

// ---- parse_dataset: read_dataset on text already read (carm-fit reads the file once) ----

void expect_same_dataset(const Dataset& a, const Dataset& b) {
  EXPECT_EQ(a.width, b.width);
  EXPECT_EQ(a.height, b.height);
  EXPECT_TRUE(same_bits(a.pixel_spacing_mm, b.pixel_spacing_mm));
  EXPECT_EQ(a.device, b.device);
  EXPECT_EQ(a.phantom_name, b.phantom_name);
  EXPECT_EQ(a.dewarped, b.dewarped);
  EXPECT_EQ(a.path, b.path);
  EXPECT_EQ(a.warnings, b.warnings);
  ASSERT_EQ(a.phantom.size(), b.phantom.size());
  for (const auto& [id, X] : a.phantom) {
    ASSERT_EQ(b.phantom.count(id), 1u) << id;
    for (int c = 0; c < 3; ++c) EXPECT_TRUE(same_bits(b.phantom.at(id)[c], X[c])) << id;
  }
  ASSERT_EQ(a.views.size(), b.views.size());
  for (std::size_t j = 0; j < a.views.size(); ++j) {
    const DatasetView &x = a.views[j], &y = b.views[j];
    EXPECT_TRUE(same_bits(x.alpha_deg, y.alpha_deg) && same_bits(x.beta_deg, y.beta_deg) &&
                same_bits(x.sid_mm, y.sid_mm))
        << j;
    EXPECT_EQ(x.setup, y.setup) << j;
    EXPECT_EQ(x.image, y.image) << j;
    ASSERT_EQ(x.points.size(), y.points.size()) << j;
    for (std::size_t k = 0; k < x.points.size(); ++k)
      EXPECT_TRUE(x.points[k].id == y.points[k].id && same_bits(x.points[k].u, y.points[k].u) &&
                  same_bits(x.points[k].v, y.points[k].v))
          << j << " " << k;
  }
}

TEST(DatasetParse, SameDatasetAsReadingTheFileAndSameDigest) {
  SimOptions opt;
  opt.noise_px = 0.3;
  opt.drop_fraction = 0.97;  // some views fall under 20 points: warnings to compare too
  opt.sids = {900.0, 1100.0};
  opt.plate_series = true;
  Dataset d = simulate(random_carm(5), opt);
  d.views[1].image = "v1.png";
  d.dewarped = true;
  std::string text = dataset_to_json(d, "memory");
  text.insert(1, "\n  \"comment\": \"a key this reader does not know\",");
  const std::string path = temp_path("parse.json");
  write_file(path, text);

  const Dataset from_file = read_dataset(path);
  const Dataset from_text = parse_dataset(text, path);
  EXPECT_EQ(read_dataset_text(path), text);
  // The digest carm-fit takes of the bytes it parsed is the file's digest.
  EXPECT_EQ(sha256(text.data(), text.size()), sha256_file(path));
  std::remove(path.c_str());

  ASSERT_FALSE(from_file.warnings.empty());
  EXPECT_NE(from_file.warnings.front().find("comment"), std::string::npos)
      << from_file.warnings.front();
  bool few = false;
  for (const std::string& w : from_file.warnings)
    few = few || w.find("weakly") != std::string::npos;
  EXPECT_TRUE(few) << "no view was under 20 points; raise drop_fraction";
  EXPECT_EQ(from_text.path, path);
  EXPECT_TRUE(from_text.dewarped);
  EXPECT_EQ(from_text.views[1].image, "v1.png");
  expect_same_dataset(from_file, from_text);
}

// Each failure of parse_dataset is read_dataset's, word for word, naming the path it is given.
TEST(DatasetParse, ErrorsAreThoseOfReadDataset) {
  Json missing = base_doc();
  cJSON_DeleteItemFromObject(view(missing.get(), 2), "sid_mm");
  Json bad_id = base_doc();
  cJSON_SetNumberValue(cJSON_GetArrayItem(view_point(bad_id.get(), 1, 3), 0), 42);
  std::string bad_json = print(base_doc().get());
  bad_json.insert(bad_json.find("\"views\""), "@");
  const std::string cases[] = {print(missing.get()), print(bad_id.get()), bad_json, "[1, 2]", ""};
  for (const std::string& text : cases) {
    std::string path;
    const std::string from_file = error_of(text, "parse_error", &path);
    std::string from_text;
    try {
      parse_dataset(text, path);
      ADD_FAILURE() << "parse_dataset accepted what read_dataset refused: " << from_file;
    } catch (const DatasetError& e) {
      from_text = e.what();
    }
    EXPECT_EQ(from_text, from_file);
    EXPECT_EQ(from_text.rfind(path + ": ", 0), 0u) << from_text;
  }
}

TEST(DatasetWrite, AtomicReplaceAndCleanFailure) {
  SimOptions opt;
  opt.orientations = {{0, 0}, {10, 0}, {0, 10}};
  const Dataset d = simulate(default_carm(), opt);
  const std::string path = temp_path("atomic.json");
  write_file(path, "old contents");
  write_dataset(d, path);
  EXPECT_EQ(read_dataset(path).views.size(), 3u);
  std::remove(path.c_str());

  // A folder that does not exist: an error naming the target, and no file left behind.
  const std::string bad = temp_path("no_such_dir") + "/x.json";
  try {
    write_dataset(d, bad);
    FAIL() << "no error";
  } catch (const DatasetError& e) {
    EXPECT_NE(std::string(e.what()).find(bad), std::string::npos) << e.what();
  }

  // A non-finite value cannot be written; the old file stays as it was.
  Dataset nan = d;
  nan.views[1].points[2].u = std::nan("");
  write_file(path, "old contents");
  try {
    write_dataset(nan, path);
    FAIL() << "no error";
  } catch (const DatasetError& e) {
    EXPECT_NE(std::string(e.what()).find("views[1].points[2]"), std::string::npos) << e.what();
  }
  std::ifstream f(path);
  std::stringstream ss;
  ss << f.rdbuf();
  EXPECT_EQ(ss.str(), "old contents");
  std::remove(path.c_str());
}

}  // namespace
}  // namespace carm::fit
