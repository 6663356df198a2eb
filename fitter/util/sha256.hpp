// SHA-256 (FIPS 180-4) of bytes or of a file, for the dataset digest in the blob's META.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <string>

namespace carm::fit {

using Sha256Digest = std::array<std::uint8_t, 32>;

// Incremental hasher: update() any number of times, then finish() once.
class Sha256 {
 public:
  Sha256();
  void update(const void* data, std::size_t size);
  Sha256Digest finish();

 private:
  void compress(const std::uint8_t* block);
  std::uint32_t h_[8];
  std::uint8_t buffer_[64];
  std::size_t buffered_ = 0;
  std::uint64_t total_bytes_ = 0;
};

Sha256Digest sha256(const void* data, std::size_t size);
// Throws std::runtime_error naming the file when it cannot be read.
Sha256Digest sha256_file(const std::string& path);

}  // namespace carm::fit
