// carm_util: SHA-256 against the FIPS 180-4 example vectors and sha256sum, hex, atomic writes.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <string>

#include "util/file_io.hpp"
#include "util/hex.hpp"
#include "util/sha256.hpp"

using namespace carm::fit;

namespace {
std::string hex_of(const Sha256Digest& d) {
  return to_hex(d.data(), d.size());
}
std::string sha_hex(const std::string& s) {
  return hex_of(sha256(s.data(), s.size()));
}
}  // namespace

TEST(Sha256, FipsExampleVectors) {
  EXPECT_EQ(sha_hex(""), "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
  EXPECT_EQ(sha_hex("abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  EXPECT_EQ(sha_hex("abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq"),
            "248d6a61d20638b8e5c026930c3e6039a33ce45964ff2167f6ecedd419db06c1");
  // One million 'a', fed in uneven pieces to exercise the block buffering.
  Sha256 h;
  const std::string chunk(997, 'a');
  std::size_t left = 1000000;
  while (left > 0) {
    const std::size_t n = std::min(left, chunk.size());
    h.update(chunk.data(), n);
    left -= n;
  }
  EXPECT_EQ(hex_of(h.finish()), "cdc76e5c9914fb9281a1c7e284d73e67f1809a48a497200e046d39ccc7112cd0");
}

TEST(Sha256, RealFileAgreesWithSha256sum) {
  const std::string path =
      std::string(CARM_SHARED_DIR) + "/data/conrad-artis-projtable/projTable.txt";
  if (!std::filesystem::exists(path)) GTEST_SKIP() << "shared data absent: " << path;
  std::FILE* p = ::popen(("sha256sum '" + path + "'").c_str(), "r");
  if (!p) GTEST_SKIP() << "cannot run sha256sum";
  char out[65] = {0};
  const std::size_t n = std::fread(out, 1, 64, p);
  const int rc = ::pclose(p);
  if (n != 64 || rc != 0) GTEST_SKIP() << "sha256sum not available";
  EXPECT_EQ(hex_of(sha256_file(path)), std::string(out, 64));
  EXPECT_THROW(sha256_file(path + ".does-not-exist"), std::runtime_error);
}

TEST(Hex, RoundTripAndErrors) {
  const std::vector<std::uint8_t> bytes = {0x00, 0x7f, 0x80, 0xff, 0x1a};
  EXPECT_EQ(to_hex(bytes.data(), bytes.size()), "007f80ff1a");
  EXPECT_EQ(from_hex("007F80ff1a"), bytes);
  EXPECT_THROW(from_hex("abc"), std::invalid_argument);
  EXPECT_THROW(from_hex("zz"), std::invalid_argument);
}

TEST(WriteFileAtomic, ReplacesWholeOrLeavesTheOldFile) {
  namespace fs = std::filesystem;
  const fs::path dir = fs::temp_directory_path() / ("carm_util_test_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const std::string path = (dir / "out.bin").string();
  write_file_atomic(path, std::string("first"));
  write_file_atomic(path, std::vector<std::uint8_t>{1, 2, 3});
  EXPECT_EQ(read_file_bytes(path), (std::vector<std::uint8_t>{1, 2, 3}));
  // A second file in a folder that does not exist: neither is renamed into place.
  EXPECT_THROW(write_files_atomic(
                   {{(dir / "a.bin").string(), {9}}, {(dir / "nope" / "b.bin").string(), {9}}}),
               std::runtime_error);
  EXPECT_FALSE(fs::exists(dir / "a.bin"));
  std::size_t files = 0;
  for (const auto& e : fs::directory_iterator(dir)) ++files, (void)e;
  EXPECT_EQ(files, 1u);  // no temp files left behind
  EXPECT_THROW(read_file_bytes((dir / "missing").string()), std::runtime_error);
  fs::remove_all(dir);
}
