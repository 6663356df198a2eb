// The blob writer's refusal of a bad model, checked the same way by every blob test: the
// error names the field, in its field() and in its message.
#pragma once

#include <gtest/gtest.h>

#include <string>

#include "blob/blob.hpp"

inline void expect_write_rejected(const carm::fit::Model& m, const std::string& field) {
  try {
    carm::fit::encode_blob(m);
    ADD_FAILURE() << "wrote a model that is bad in " << field;
  } catch (const carm::fit::BlobError& e) {
    EXPECT_EQ(e.field(), field) << e.what();
    EXPECT_NE(std::string(e.what()).find(field), std::string::npos) << e.what();
  }
}
