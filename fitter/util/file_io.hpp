// Whole-file reads and atomic writes (temp file in the same folder, then rename), so a
// crash or a full disk never leaves a half-written output under the final name.
#pragma once

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

namespace carm::fit {

// Throws std::runtime_error naming the file on any failure.
std::vector<std::uint8_t> read_file_bytes(const std::string& path);

// Writes `bytes` to `path` through `path.tmp-<pid>` + fsync + rename. On failure the
// temp file is removed, `path` is left as it was, and std::runtime_error names the file.
void write_file_atomic(const std::string& path, const std::vector<std::uint8_t>& bytes);
void write_file_atomic(const std::string& path, const std::string& text);

// Several files that must appear together: every temp file is written first, then all
// are renamed. Nothing is renamed unless every write succeeded.
void write_files_atomic(
    const std::vector<std::pair<std::string, std::vector<std::uint8_t>>>& files);

}  // namespace carm::fit
