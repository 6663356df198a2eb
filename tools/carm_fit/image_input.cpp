#include "image_input.hpp"

#include "board/board.hpp"
#include "detect_options/detect_options.hpp"
#include "imageio/imageio.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>

namespace carm::fit {
namespace fs = std::filesystem;

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

Sha256Digest digest_files(const std::vector<std::string>& files) {
  Sha256 h;
  for (const std::string& f : files) {
    const Sha256Digest d = sha256_file(f);
    h.update(d.data(), d.size());
  }
  return h.finish();
}

// `tool` (a const char*) prefixes the line: the program that runs the detection.
void print_line(const std::string& line, void* tool) {
  std::fprintf(stderr, "%s: %s\n", static_cast<const char*>(tool), line.c_str());
}

}  // namespace

ImageInput image_input_from_views(const std::vector<ImageView>& views) {
  ImageInput out;
  for (const ImageView& v : views) {
    out.files.push_back(v.file);
    out.geometry.push_back({v.alpha_deg, v.beta_deg, v.sid_mm});
  }
  out.digest = digest_files(out.files);
  return out;
}

bool find_image_folder(const std::string& path, ImageInput* in) {
  std::error_code ec;
  if (!fs::is_directory(path, ec)) return false;
  ImageFolderListing listing;
  try {
    listing = list_image_folder(path);  // by content: .IMA and extension-less DICOM too
  } catch (const ImageError& e) {
    throw DatasetError(e.what());
  }
  const std::string skipped = skipped_files_line(path, listing);
  if (listing.images.empty())
    throw DatasetError(path + ": the folder holds no image files (DICOM, PNG, TIFF or PNM, "
                       "told by content)" + (skipped.empty() ? "" : "; " + skipped.substr(path.size() + 2)) +
                       "; pass a dataset JSON or a folder of the console's DICOM exports");
  ImageInput out;
  out.files = listing.images;
  out.skipped = skipped;
  out.geometry.assign(out.files.size(), DetectGeometry{kNaN, kNaN, kNaN});
  out.digest = digest_files(out.files);
  *in = std::move(out);
  return true;
}

Dataset detect_image_input(const ImageInput& in, const std::string& phantom_path,
                           const DetectOptions& opt, bool quiet, const char* tool) {
  const Phantom board = phantom_path.empty() ? Phantom(default_board()) : read_phantom(phantom_path);
  if (!in.skipped.empty() && !quiet) std::fprintf(stderr, "%s: %s\n", tool, in.skipped.c_str());
  if (phantom_path.empty() && !quiet)
    std::fprintf(stderr, "%s: no --phantom given: detecting the default board "
                         "(docs/board.md); pass --phantom BOARD.json for another\n", tool);
  opt.validate();
  std::vector<ViewDetection> dets;
  Dataset d = detect_dataset(in.files, board, opt, in.geometry, quiet ? nullptr : print_line,
                             const_cast<char*>(tool), &dets);
  // Not "no motion views" from the fit: why detection found nothing, over all images.
  if (d.views.empty() && !dets.empty()) throw DatasetError(refusal_summary(dets, opt));
  return d;
}

}  // namespace carm::fit
