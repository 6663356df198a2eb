// Whole-file helpers shared by the imageio tests (byte checks done without the code under test).
#pragma once

#include <fstream>
#include <iterator>
#include <string>

inline std::string file_bytes(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
}
