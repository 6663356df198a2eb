// Test helper: reads blobs framed as (u32 little-endian length, bytes)... from stdin and
// prints one line per blob: "ok" or "bad OFFSET FIELD" from the C++ reader. The Python
// test feeds it the same corrupted files as the Python decoder, to compare verdicts.
#include "blob/blob.hpp"

#include <cstdio>
#include <vector>

int main() {
  std::vector<std::uint8_t> blob;
  unsigned char len_bytes[4];
  while (std::fread(len_bytes, 1, 4, stdin) == 4) {
    const std::size_t n = len_bytes[0] | (len_bytes[1] << 8) | (len_bytes[2] << 16) |
                          (static_cast<std::size_t>(len_bytes[3]) << 24);
    blob.resize(n);
    if (n && std::fread(blob.data(), 1, n, stdin) != n) {
      std::fprintf(stderr, "blob_verdicts: truncated input\n");
      return 2;
    }
    try {
      carm::fit::decode_blob(blob.data(), blob.size());
      std::printf("ok\n");
    } catch (const carm::fit::BlobError& e) {
      std::printf("bad %zu %s\n", e.offset(), e.field().c_str());
    }
  }
  return 0;
}
