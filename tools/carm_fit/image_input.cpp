#include "image_input.hpp"

#include "board/board.hpp"
#include "imageio/imageio.hpp"

#include <cjson/cJSON.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>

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

double number_or_nan(const cJSON* v, const char* key) {
  const cJSON* x = cJSON_GetObjectItemCaseSensitive(v, key);
  return cJSON_IsNumber(x) ? x->valuedouble : kNaN;
}

// A dataset of image-only views: every view has "image" and no "points".
bool image_views(const std::string& path, ImageInput* in) {
  std::ifstream f(path, std::ios::binary);
  if (!f) return false;  // read_dataset reports the missing file with its own message
  std::stringstream ss;
  ss << f.rdbuf();
  const std::string text = ss.str();
  cJSON* root = cJSON_Parse(text.c_str());
  if (!root) return false;  // malformed: read_dataset names the line
  const cJSON* views = cJSON_GetObjectItemCaseSensitive(root, "views");
  bool all_images = cJSON_IsArray(views) && cJSON_GetArraySize(views) > 0;
  ImageInput out;
  const fs::path dir = fs::path(path).parent_path();
  for (const cJSON* v = all_images ? views->child : nullptr; v && all_images; v = v->next) {
    const cJSON* image = cJSON_GetObjectItemCaseSensitive(v, "image");
    const cJSON* points = cJSON_GetObjectItemCaseSensitive(v, "points");
    if (!cJSON_IsString(image) || (points && cJSON_GetArraySize(points) > 0)) {
      all_images = false;
      break;
    }
    out.files.push_back((dir / image->valuestring).string());
    out.geometry.push_back({number_or_nan(v, "alpha_deg"), number_or_nan(v, "beta_deg"),
                            number_or_nan(v, "sid_mm")});
  }
  cJSON_Delete(root);
  if (!all_images) return false;
  for (const std::string& file : out.files)
    if (!fs::exists(file))
      throw DatasetError(path + ": view image " + file + " does not exist (paths are relative to "
                         "the dataset file)");
  out.digest = digest_files(out.files);
  *in = std::move(out);
  return true;
}

void print_line(const std::string& line, void*) {
  std::fprintf(stderr, "carm-fit: %s\n", line.c_str());
}

}  // namespace

bool find_image_input(const std::string& path, ImageInput* in) {
  std::error_code ec;
  if (!fs::is_directory(path, ec)) return image_views(path, in);
  ImageInput out;
  for (const auto& e : fs::directory_iterator(path, ec))
    if (e.is_regular_file() && has_image_file_name(e.path().string())) out.files.push_back(e.path().string());
  std::sort(out.files.begin(), out.files.end());
  if (out.files.empty())
    throw DatasetError(path + ": the folder holds no image files (.dcm, .png, .tif); pass a "
                       "dataset JSON or a folder of the console's DICOM exports");
  out.geometry.assign(out.files.size(), DetectGeometry{kNaN, kNaN, kNaN});
  out.digest = digest_files(out.files);
  *in = std::move(out);
  return true;
}

Dataset detect_image_input(const ImageInput& in, const std::string& phantom_path, bool dewarp,
                           bool quiet) {
  const Board board = phantom_path.empty() ? default_board() : read_board(phantom_path);
  if (phantom_path.empty() && !quiet)
    std::fprintf(stderr, "carm-fit: no --phantom given: detecting the default board "
                         "(docs/board.md); pass --phantom BOARD.json for another\n");
  DetectOptions opt;
  opt.dewarp = dewarp;
  opt.validate();
  return detect_dataset(in.files, board, opt, in.geometry, quiet ? nullptr : print_line,
                        nullptr, nullptr);
}

}  // namespace carm::fit
