// The .carm blob of docs/blob-format.md (version 1.1): the writer the fitter uses, a
// validating C++ reader (tests, round trips), and the readable JSON twin MODEL.json.
#pragma once

#include <cstddef>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include "model/model.hpp"
#include "util/blob_limits.hpp"  // kBlobMax*: what the default runtime loads

namespace carm::fit {

constexpr std::uint16_t kBlobVersionMajor = 1;
constexpr std::uint16_t kBlobVersionMinor = 2;  // the newest minor this code reads and writes

// The minor version encode_blob writes for a model: 2 when a read-out flag is set (MODL
// bits 1, 2 are new in 1.2), else 1 for FLEX (its section is new in 1.1), else 0, so that
// every other model's bytes stay those of the writer that first wrote it.
std::uint16_t blob_version_minor(const Model& m);

// A model that cannot be written, or bytes that are not a valid blob. what() names the
// field (e.g. "KINE.a") and, for a reader error, the byte offset of the first bad field.
class BlobError : public std::runtime_error {
 public:
  static constexpr std::size_t kNoOffset = static_cast<std::size_t>(-1);
  BlobError(const std::string& message, std::size_t offset, std::string field);
  std::size_t offset() const { return offset_; }  // kNoOffset for writer errors
  const std::string& field() const { return field_; }

 private:
  std::size_t offset_;
  std::string field_;
};

// CRC-32 of section 2.3 (ISO-HDLC, as zlib and PNG).
std::uint32_t crc32(const std::uint8_t* data, std::size_t size);

// The model exactly as encode_blob writes it: checked against every rule a reader applies
// (throws BlobError naming the field), the axis normalised, rotations projected onto SO(3)
// by SVD, and the fields that the model kind does not store reset to their defaults.
// decode_blob(encode_blob(m)) equals canonical_model(m) bit for bit.
Model canonical_model(const Model& m);

// All sections of the kind, META included; little-endian on any host.
std::vector<std::uint8_t> encode_blob(const Model& m);

// Full validation of section 4 before any value is used; throws BlobError with the offset.
Model decode_blob(const std::uint8_t* data, std::size_t size);
inline Model decode_blob(const std::vector<std::uint8_t>& bytes) {
  return decode_blob(bytes.data(), bytes.size());
}

// The JSON twin: one object per section, fields named as in the spec, doubles as %.17g,
// plus "format": "carm-model-json" and "blob_version": "1.0" ("1.1" for FLEX). Validates
// like encode_blob.
std::string blob_to_json(const Model& m);

// Writes X.carm and its twin X.json (carm_path must end in ".carm"): both are written to
// temp files first and renamed only when both are complete. Throws BlobError for a model
// that cannot be written, std::runtime_error (naming the file) for I/O failures.
void write_model_files(const Model& m, const std::string& carm_path);

}  // namespace carm::fit
