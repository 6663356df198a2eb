// The test documents of the dataset tests: a small valid dataset as a cJSON tree, edited by
// each test, written to a temporary file and read back.
#pragma once

#include <cjson/cJSON.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdio>
#include <fstream>
#include <initializer_list>
#include <memory>
#include <string>

#include "dataset/dataset.hpp"

namespace carm::fit::test {

using Json = std::unique_ptr<cJSON, decltype(&cJSON_Delete)>;

inline std::string temp_path(const std::string& name) {
  return ::testing::TempDir() + "carm_dataset_test_" + std::to_string(::getpid()) + "_" + name;
}

inline void write_file(const std::string& path, const std::string& text) {
  std::ofstream f(path, std::ios::binary);
  f << text;
}

// A valid file: a 3 x 3 grid phantom (ids 0..8) and 4 views of all 9 points.
inline Json base_doc() {
  Json root(cJSON_CreateObject(), &cJSON_Delete);
  cJSON* r = root.get();
  cJSON_AddStringToObject(r, "format", "carm-dataset");
  cJSON_AddNumberToObject(r, "version", 1);
  cJSON* image = cJSON_AddObjectToObject(r, "image");
  cJSON_AddNumberToObject(image, "width", 100);
  cJSON_AddNumberToObject(image, "height", 80);
  cJSON_AddNumberToObject(image, "pixel_spacing_mm", 0.2);
  cJSON* ph = cJSON_AddObjectToObject(r, "phantom");
  cJSON_AddStringToObject(ph, "name", "grid3");
  cJSON* pts = cJSON_AddArrayToObject(ph, "points");
  for (int id = 0; id < 9; ++id) {
    const double p[4] = {double(id), 10.0 * (id % 3), 10.0 * (id / 3), 0.0};
    cJSON_AddItemToArray(pts, cJSON_CreateDoubleArray(p, 4));
  }
  cJSON_AddStringToObject(r, "device", "test");
  cJSON* views = cJSON_AddArrayToObject(r, "views");
  for (int j = 0; j < 4; ++j) {
    cJSON* v = cJSON_CreateObject();
    cJSON_AddNumberToObject(v, "alpha_deg", 10.0 * j);
    cJSON_AddNumberToObject(v, "beta_deg", -5.0 * j);
    cJSON_AddNumberToObject(v, "sid_mm", 1000);
    cJSON_AddStringToObject(v, "setup", "motion");
    cJSON* vp = cJSON_AddArrayToObject(v, "points");
    for (int id = 0; id < 9; ++id) {
      const double p[3] = {double(id), 20.0 + 5.0 * (id % 3) + j, 20.0 + 5.0 * (id / 3)};
      cJSON_AddItemToArray(vp, cJSON_CreateDoubleArray(p, 3));
    }
    cJSON_AddItemToArray(views, v);
  }
  return root;
}

inline cJSON* view(cJSON* doc, int j) {
  return cJSON_GetArrayItem(cJSON_GetObjectItem(doc, "views"), j);
}
inline cJSON* view_point(cJSON* doc, int j, int k) {
  return cJSON_GetArrayItem(cJSON_GetObjectItem(view(doc, j), "points"), k);
}

inline std::string print(const cJSON* doc) {
  std::unique_ptr<char, decltype(&cJSON_free)> s(cJSON_Print(doc), &cJSON_free);
  return s.get();
}

// Reads `text` from a file named after the test and returns the DatasetError's message.
inline std::string error_of(const std::string& text, const std::string& name,
                            std::string* path_out) {
  const std::string path = temp_path(name + ".json");
  write_file(path, text);
  *path_out = path;
  try {
    read_dataset(path);
  } catch (const DatasetError& e) {
    std::remove(path.c_str());
    return e.what();
  }
  std::remove(path.c_str());
  ADD_FAILURE() << "read_dataset accepted " << name;
  return "";
}

inline void expect_names(const std::string& msg, const std::string& path,
                         std::initializer_list<const char*> parts) {
  EXPECT_NE(msg.find(path), std::string::npos) << msg;
  for (const char* p : parts)
    EXPECT_NE(msg.find(p), std::string::npos) << "'" << p << "' not in: " << msg;
}

// Reads `text` from a file named after the test; the dataset (and its warnings).
inline Dataset read_text(const std::string& text, const std::string& name) {
  const std::string path = temp_path(name + ".json");
  write_file(path, text);
  try {
    Dataset d = read_dataset(path);
    std::remove(path.c_str());
    return d;
  } catch (...) {
    std::remove(path.c_str());
    throw;
  }
}

// Sets a number in view j of `doc`.
inline void set_view_number(cJSON* doc, int j, const char* key, double v) {
  cJSON_ReplaceItemInObject(view(doc, j), key, cJSON_CreateNumber(v));
}

}  // namespace carm::fit::test
