#include "blob/blob_internal.hpp"
#include "util/utf8.hpp"

namespace carm::fit {

BlobError::BlobError(const std::string& message, std::size_t offset, std::string field)
    : std::runtime_error(message), offset_(offset), field_(std::move(field)) {}

std::uint32_t crc32(const std::uint8_t* data, std::size_t size) {
  std::uint32_t crc = 0xFFFFFFFFu;
  for (std::size_t i = 0; i < size; ++i) {
    crc ^= data[i];
    for (int bit = 0; bit < 8; ++bit) crc = (crc >> 1) ^ (0xEDB88320u & (0u - (crc & 1u)));
  }
  return crc ^ 0xFFFFFFFFu;
}

std::uint16_t blob_version_minor(const Model& m) {
  if (m.flags & (kModelMirroredU | kModelMirroredV)) return 2;
  return m.kind == ModelKind::Flex ? 1 : 0;
}

namespace blob_detail {

bool needs_kine(ModelKind k) {
  return k != ModelKind::PerView;
}
bool needs_ppol(ModelKind k) {
  return k == ModelKind::M2 || k == ModelKind::M3 || k == ModelKind::Dumay ||
         k == ModelKind::Flex;
}
bool needs_view(ModelKind k) {
  return k == ModelKind::M1 || k == ModelKind::PerView;
}
bool needs_flex(ModelKind k) {
  return k == ModelKind::Flex;
}
bool valid_kind(std::uint32_t k) {
  return k >= 1 && k <= 6;
}
bool focal_kind_allowed(ModelKind k, std::uint32_t focal_kind) {
  const bool either = k == ModelKind::Dumay || k == ModelKind::Flex;
  if (focal_kind == static_cast<std::uint32_t>(FocalKind::Fixed)) return k != ModelKind::M3;
  if (focal_kind == static_cast<std::uint32_t>(FocalKind::LinearSid))
    return k == ModelKind::M3 || either;
  return false;
}
int flex_max_order(std::uint32_t basis_kind) {
  if (basis_kind == static_cast<std::uint32_t>(FlexBasisKind::Poly)) return kMaxDegree;
  if (basis_kind == static_cast<std::uint32_t>(FlexBasisKind::Gravity)) return kMaxGravityOrder;
  return -1;
}

double orthonormality_error(const Mat3& R) {
  return (R.transpose() * R - Mat3::Identity()).cwiseAbs().maxCoeff();
}

bool is_valid_utf8(const std::string& s) {
  // NUL is UTF-8, but a C reader would see the string end there
  return s.find('\0') == std::string::npos && valid_utf8(s);
}

}  // namespace blob_detail
}  // namespace carm::fit
