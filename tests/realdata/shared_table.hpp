// The CONRAD projTable in the shared data folder, and the skip when that folder is absent;
// for the tests of tests/realdata.
#pragma once

#include <gtest/gtest.h>

#include <filesystem>
#include <string>

#include "import_projtable/projtable.hpp"

inline std::string table_path() {
  return std::string(CARM_SHARED_DIR) + "/data/conrad-artis-projtable/projTable.txt";
}

#define SKIP_WITHOUT_DATA()                                                              \
  if (!std::filesystem::exists(table_path()))                                            \
  GTEST_SKIP() << "shared data absent: " << table_path()                                 \
               << " (set CARM_SHARED_DIR to the folder that holds data/)"

// Read once per test program.
inline const carm::fit::ProjTable& table() {
  static const carm::fit::ProjTable t = carm::fit::read_projtable(table_path());
  return t;
}
