// list_image_folder and skipped_files_line (imageio.hpp): the one folder scan that
// carm-fit and carm-detect share, by content and never by name.
#include <algorithm>
#include <filesystem>
#include <fstream>
#include <map>
#include <system_error>

#include "imageio/image_header.hpp"
#include "imageio/imageio.hpp"

namespace carm::fit {

namespace fs = std::filesystem;

ImageFolderListing list_image_folder(const std::string& dir) {
  std::error_code ec;
  std::vector<fs::path> entries;
  for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec))
    entries.push_back(it->path());
  if (ec) throw ImageError(dir + ": cannot list the folder (" + ec.message() + ")");
  std::sort(entries.begin(), entries.end());
  ImageFolderListing out;
  for (const fs::path& p : entries) {
    const std::string path = p.string();
    std::error_code e2;
    if (fs::is_directory(p, e2)) {
      out.skipped.push_back({path, "a folder, not searched"});
      continue;
    }
    if (!fs::is_regular_file(p, e2)) {
      out.skipped.push_back({path, "not a regular file"});
      continue;
    }
    if (fs::file_size(p, e2) == 0) {
      out.skipped.push_back({path, "an empty file"});
      continue;
    }
    if (!std::ifstream(path, std::ios::binary)) {
      out.skipped.push_back({path, "cannot be opened (permissions?)"});
      continue;
    }
    const ImageFormat f = sniff_image_format(path);
    if (f == ImageFormat::dicom) {
      // A DICOMDIR, a structured report or a presentation state is DICOM without an image.
      if (dicom_without_image(path)) {
        out.skipped.push_back({path, "DICOM without an image: no (7FE0,0010) PixelData, "
                                     "e.g. a DICOMDIR or a report"});
        continue;
      }
    } else if (const std::string why = unsupported_reason(f); !why.empty()) {
      out.skipped.push_back({path, why});
      continue;
    }
    out.images.push_back(path);
  }
  return out;
}

std::string skipped_files_line(const std::string& dir, const ImageFolderListing& listing) {
  if (listing.skipped.empty()) return "";
  constexpr std::size_t kMaxNames = 20;
  // Reasons in order of first appearance, each with its file names.
  std::vector<std::string> reasons;
  std::map<std::string, std::vector<std::string>> names;
  for (const SkippedFile& s : listing.skipped) {
    if (!names.count(s.reason)) reasons.push_back(s.reason);
    names[s.reason].push_back(fs::path(s.path).filename().string());
  }
  const std::size_t n = listing.skipped.size();
  std::string line = dir + ": skipped " + std::to_string(n) + (n == 1 ? " file: " : " files: ");
  std::size_t shown = 0;
  for (std::size_t r = 0; r < reasons.size() && shown < kMaxNames; ++r) {
    if (r > 0) line += "; ";
    const std::vector<std::string>& v = names[reasons[r]];
    for (std::size_t i = 0; i < v.size() && shown < kMaxNames; ++i, ++shown)
      line += (i > 0 ? ", " : "") + v[i];
    line += " (" + reasons[r] + ")";
  }
  if (shown < n) line += "; and " + std::to_string(n - shown) + " more";
  return line;
}

}  // namespace carm::fit
