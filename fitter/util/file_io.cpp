#include "util/file_io.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <stdexcept>

namespace carm::fit {

namespace {
std::string temp_name(const std::string& path) {
  return path + ".tmp-" + std::to_string(static_cast<long>(::getpid()));
}

std::runtime_error io_error(const std::string& what, const std::string& path) {
  return std::runtime_error(what + " '" + path + "': " + std::strerror(errno));
}

// Writes and fsyncs `tmp`; removes it and throws on failure.
void write_temp(const std::string& tmp, const std::vector<std::uint8_t>& bytes) {
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) throw io_error("cannot create", tmp);
  std::size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t n = ::write(fd, bytes.data() + done, bytes.size() - done);
    if (n < 0) {
      if (errno == EINTR) continue;
      const std::runtime_error e = io_error("cannot write", tmp);
      ::close(fd);
      std::remove(tmp.c_str());
      throw e;
    }
    done += static_cast<std::size_t>(n);
  }
  if (::fsync(fd) != 0 || ::close(fd) != 0) {
    const std::runtime_error e = io_error("cannot flush", tmp);
    std::remove(tmp.c_str());
    throw e;
  }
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
  std::vector<std::string> temps;
  try {
    for (const auto& [path, bytes] : files) {
      temps.push_back(temp_name(path));
      write_temp(temps.back(), bytes);
    }
  } catch (...) {
    for (const std::string& t : temps) std::remove(t.c_str());
    throw;
  }
  for (std::size_t i = 0; i < files.size(); ++i) {
    if (std::rename(temps[i].c_str(), files[i].first.c_str()) != 0) {
      const std::runtime_error e = io_error("cannot rename the temp file to", files[i].first);
      for (std::size_t j = i; j < temps.size(); ++j) std::remove(temps[j].c_str());
      throw e;
    }
  }
}

void write_file_atomic(const std::string& path, const std::vector<std::uint8_t>& bytes) {
  write_files_atomic({{path, bytes}});
}

void write_file_atomic(const std::string& path, const std::string& text) {
  write_files_atomic({{path, std::vector<std::uint8_t>(text.begin(), text.end())}});
}

}  // namespace carm::fit
