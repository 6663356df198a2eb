#include "util/file_io.hpp"

#include "util/output_set.hpp"

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <stdexcept>

namespace carm::fit {

namespace {
std::runtime_error io_error(const std::string& what, const std::string& path) {
  return std::runtime_error(what + " '" + path + "': " + std::strerror(errno));
}
}  // namespace

std::vector<std::uint8_t> read_file_bytes(const std::string& path) {
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (!f) throw io_error("cannot open", path);
  std::vector<std::uint8_t> bytes;
  std::uint8_t chunk[1 << 14];
  std::size_t n;
  while ((n = std::fread(chunk, 1, sizeof chunk, f)) > 0)
    bytes.insert(bytes.end(), chunk, chunk + n);
  const bool failed = std::ferror(f) != 0;
  std::fclose(f);
  if (failed) throw io_error("cannot read", path);
  return bytes;
}

void write_files_atomic(
    const std::vector<std::pair<std::string, std::vector<std::uint8_t>>>& files) {
  OutputSet set(program_invocation_short_name);
  for (const auto& f : files) set.output(f.first, "the output", "");
  set.check();
  for (const auto& [path, bytes] : files) set.write(path, bytes);
  set.commit();
}

void write_file_atomic(const std::string& path, const std::vector<std::uint8_t>& bytes) {
  write_files_atomic({{path, bytes}});
}

void write_file_atomic(const std::string& path, const std::string& text) {
  write_files_atomic({{path, std::vector<std::uint8_t>(text.begin(), text.end())}});
}

}  // namespace carm::fit
