// The limits of the .carm blob (docs/blob-format.md) that inputs are checked against before
// any fit: here, below both the blob module (whose writer and reader enforce them) and the
// dataset module (whose reader refuses a file the blob could not hold, naming the field), so
// that the dataset does not depend on the blob.
//
// They are what the default C runtime (include/carm/carm.h) can load: encode_blob refuses a
// model above any of them, so that every blob written loads in the default runtime.
// tests/blob/blob_limits_test.cpp checks that they equal carm.h's CARM_MAX_* defaults.
#pragma once

#include <cstddef>
#include <cstdint>

namespace carm::fit {

constexpr std::size_t kBlobMaxStringBytes = 255;    // META strings, bytes of UTF-8 (no NUL)
constexpr std::size_t kBlobMaxViews = 1024;         // = CARM_MAX_VIEWS (DOMN, any kind)
constexpr std::size_t kBlobMaxM1Views = 128;        // = CARM_MAX_M1_VIEWS
constexpr std::size_t kBlobMaxPerViewViews = 128;   // = CARM_MAX_PER_VIEW_VIEWS
constexpr int kBlobMaxPolyDegree = 6;               // = CARM_MAX_POLY_DEGREE
// MODL image_width / image_height, px; 64-bit so that it compares with int and uint32 alike.
constexpr std::int64_t kBlobMaxImageSide = 65535;

}  // namespace carm::fit
