// Whole-file helpers shared by the imageio tests (byte checks done without the code under test).
#pragma once

#include <filesystem>
#include <fstream>
#include <gtest/gtest.h>
#include <iterator>
#include <string>

inline std::string file_bytes(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
}

// An empty folder of the test's own under the test temp dir: carm_NAME.
inline std::string fresh_dir(const std::string& name) {
  const std::string d = testing::TempDir() + "carm_" + name;
  std::filesystem::remove_all(d);
  std::filesystem::create_directories(d);
  return d;
}
