// Test helper: reads blobs framed as (u32 little-endian length, bytes)... from stdin and
// prints one line per blob, so that a Python test can feed the same files to every reader
// and to the writer:
//   blob_verdicts              the C++ reader: "ok" or "bad OFFSET FIELD"
//   blob_verdicts --runtime    the C runtime's carm_load: "ok" or "bad STATUS OFFSET"
//   blob_verdicts --writer G   each framed item is a META device string: encode_blob of the
//                              golden blob G with that device, "ok" or "bad FIELD"
#include <carm/carm.h>

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "blob/blob.hpp"

namespace {

bool read_item(std::vector<std::uint8_t>& item) {
  unsigned char len_bytes[4];
  if (std::fread(len_bytes, 1, 4, stdin) != 4) return false;
  const std::size_t n = len_bytes[0] | (len_bytes[1] << 8) | (len_bytes[2] << 16) |
                        (static_cast<std::size_t>(len_bytes[3]) << 24);
  item.resize(n);
  if (n && std::fread(item.data(), 1, n, stdin) != n) {
    std::fprintf(stderr, "blob_verdicts: truncated input\n");
    std::exit(2);
  }
  return true;
}

void cpp_reader(const std::vector<std::uint8_t>& blob) {
  try {
    carm::fit::decode_blob(blob.data(), blob.size());
    std::printf("ok\n");
  } catch (const carm::fit::BlobError& e) {
    std::printf("bad %zu %s\n", e.offset(), e.field().c_str());
  }
}

void c_runtime(const std::vector<std::uint8_t>& blob) {
  static carm_model m;  // 20 KiB: not on the stack
  std::size_t bad = 0;
  const carm_status st = carm_load(&m, blob.data(), blob.size(), &bad);
  if (st == CARM_OK)
    std::printf("ok\n");
  else
    std::printf("bad %s %zu\n", carm_status_name(st), bad);
}

void writer(const carm::fit::Model& base, const std::vector<std::uint8_t>& device) {
  carm::fit::Model m = base;
  m.meta.device.assign(device.begin(), device.end());
  try {
    carm::fit::encode_blob(m);
    std::printf("ok\n");
  } catch (const carm::fit::BlobError& e) {
    std::printf("bad %s\n", e.field().c_str());
  }
}

}  // namespace

int main(int argc, char** argv) {
  const std::string mode = argc > 1 ? argv[1] : "";
  carm::fit::Model base;
  if (mode == "--writer") {
    if (argc != 3) return 2;
    std::ifstream in(argv[2], std::ios::binary);
    const std::vector<std::uint8_t> bytes((std::istreambuf_iterator<char>(in)),
                                          std::istreambuf_iterator<char>());
    base = carm::fit::decode_blob(bytes);
  } else if (!(mode.empty() || mode == "--runtime") || argc > 2) {
    std::fprintf(stderr, "usage: blob_verdicts [--runtime | --writer GOLDEN.carm] < framed\n");
    return 2;
  }
  std::vector<std::uint8_t> item;
  while (read_item(item)) {
    if (mode == "--writer")
      writer(base, item);
    else if (mode == "--runtime")
      c_runtime(item);
    else
      cpp_reader(item);
  }
  return 0;
}
