#include "dataset_input.hpp"

#include <cjson/cJSON.h>

#include <filesystem>
#include <limits>

namespace carm::fit {
namespace fs = std::filesystem;

namespace {

double number_or_nan(const cJSON* v, const char* key) {
  const cJSON* x = cJSON_GetObjectItemCaseSensitive(v, key);
  return cJSON_IsNumber(x) ? x->valuedouble : std::numeric_limits<double>::quiet_NaN();
}

// Every view has "image" and no "points": the views, else nothing. A tree that is not a
// dataset at all gives nothing too; dataset_from_json then names what is wrong with it.
std::vector<ImageView> image_only_views(const cJSON* root, const std::string& path) {
  const cJSON* views = cJSON_GetObjectItemCaseSensitive(root, "views");
  if (!cJSON_IsArray(views) || cJSON_GetArraySize(views) == 0) return {};
  std::vector<ImageView> out;
  const fs::path dir = fs::path(path).parent_path();
  for (const cJSON* v = views->child; v; v = v->next) {
    const cJSON* image = cJSON_GetObjectItemCaseSensitive(v, "image");
    const cJSON* points = cJSON_GetObjectItemCaseSensitive(v, "points");
    if (!cJSON_IsString(image) || (points && cJSON_GetArraySize(points) > 0)) return {};
    out.push_back({(dir / image->valuestring).string(), number_or_nan(v, "alpha_deg"),
                   number_or_nan(v, "beta_deg"), number_or_nan(v, "sid_mm")});
  }
  for (const ImageView& view : out)
    if (!fs::exists(view.file))
      throw DatasetError(path + ": view image " + view.file +
                         " does not exist (paths are "
                         "relative to the dataset file)");
  return out;
}

}  // namespace

DatasetInput read_dataset_input(const std::string& path) {
  DatasetInput in;
  const std::string text = read_dataset_text(path);
  in.file_digest = sha256(text.data(), text.size());
  in.json = parse_dataset_json(text, path);
  in.image_views = image_only_views(in.json.get(), path);
  return in;
}

}  // namespace carm::fit
