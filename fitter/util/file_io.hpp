// Whole-file reads and atomic writes (temp file in the same folder, then rename), so a
// crash or a full disk never leaves a half-written output under the final name. The writes
// are OutputSet (output_set.hpp) without inputs or a lock: tools use OutputSet directly.
#pragma once

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

namespace carm::fit {

// Throws std::runtime_error naming the file on any failure.
std::vector<std::uint8_t> read_file_bytes(const std::string& path);

// Writes `bytes` to `path` through `.NAME.tmp-<pid>-<k>` + fsync + rename + fsync of the
// folder. On failure the temp file is removed, `path` is left as it was, and
// std::runtime_error (OutputPathError, OutputWriteError) names the file.
void write_file_atomic(const std::string& path, const std::vector<std::uint8_t>& bytes);
void write_file_atomic(const std::string& path, const std::string& text);

// Several files that must appear together: every temp file is written first, then all
// are renamed with SIGINT/SIGTERM/SIGHUP held back; a failed rename puts the others back.
void write_files_atomic(
    const std::vector<std::pair<std::string, std::vector<std::uint8_t>>>& files);

}  // namespace carm::fit
