// Shared between the writer and the reader: tags, sizes, and the validation helpers that
// both apply, so the two sides cannot drift apart.
#pragma once

#include <string>

#include "blob/blob.hpp"

namespace carm::fit::blob_detail {

constexpr std::uint8_t kMagic[8] = {0x89, 'C', 'A', 'R', 'M', '\r', '\n', 0x1a};
constexpr std::size_t kHeaderSize = 24, kSectionHeaderSize = 16, kCrcSize = 4;
constexpr std::uint32_t kMaxSections = 64, kMaxViews = 1024, kMaxDegree = 6;
constexpr std::uint32_t kCriticalBit = 1u;
constexpr std::size_t kModlSize = 24, kKineSize = 224, kIntrSize = 24, kMetaFixedSize = 80;
constexpr std::size_t kFlexFixedSize = 128;  // FLEX (1.1) before its coefficients
constexpr std::uint32_t kMaxGravityOrder = 2;
constexpr double kRotationTol = 1e-9, kAxisTol = 1e-9;
constexpr double kMaxAngleDeg = 360.0;  // DOMN angles (limits and views): one turn at most

// Sections a model kind must / must not carry (section 3).
bool needs_kine(ModelKind k);  // also INTR
bool needs_ppol(ModelKind k);
bool needs_view(ModelKind k);
bool needs_flex(ModelKind k);  // 1.1
bool valid_kind(std::uint32_t k);
// INTR.focal_kind allowed for the model kind (M1, M2: FIXED; M3: LINEAR_SID; DUMAY and
// FLEX: either).
bool focal_kind_allowed(ModelKind k, std::uint32_t focal_kind);
// Highest order of a FLEX basis kind (1 POLY, 2 GRAVITY); -1 for an unknown basis kind.
int flex_max_order(std::uint32_t basis_kind);

// Largest |R^T R - I| element.
double orthonormality_error(const Mat3& R);
// UTF-8 as META strings need it (section 3.7): shortest forms, no surrogates, at most
// U+10FFFF, and no NUL.
bool is_valid_utf8(const std::string& s);
// A section tag byte: printable ASCII, 0x20 .. 0x7E (section 2.2).
inline bool is_tag_byte(std::uint8_t c) { return c >= 0x20 && c <= 0x7E; }

}  // namespace carm::fit::blob_detail
