#include "dataset_input.hpp"

#include <cjson/cJSON.h>

#include <cmath>
#include <filesystem>
#include <limits>
#include <utility>

namespace carm::fit {
namespace fs = std::filesystem;

namespace {

double number_or_nan(const cJSON* v, const char* key) {
  const cJSON* x = cJSON_GetObjectItemCaseSensitive(v, key);
  return cJSON_IsNumber(x) ? x->valuedouble : std::numeric_limits<double>::quiet_NaN();
}

// The range checks of the dataset reader on image-only views whose angles and SID are all
// given, so that a bad angle is named before every image is detected. Only refusals count
// here: the Dataset built from the images is checked again (and unwrapped, with a warning).
void refuse_unphysical(const cJSON* views, const std::string& path) {
  Dataset d;
  d.path = path;
  for (const cJSON* v = views->child; v; v = v->next) {
    DatasetView dv;
    dv.alpha_deg = number_or_nan(v, "alpha_deg");
    dv.beta_deg = number_or_nan(v, "beta_deg");
    dv.sid_mm = number_or_nan(v, "sid_mm");
    if (std::isnan(dv.alpha_deg) || std::isnan(dv.beta_deg) || std::isnan(dv.sid_mm)) return;
    const cJSON* setup = cJSON_GetObjectItemCaseSensitive(v, "setup");
    if (cJSON_IsString(setup) && std::string(setup->valuestring) == "plate-on-detector")
      dv.setup = Setup::PlateOnDetector;
    d.views.push_back(dv);
  }
  check_dataset_physics(d);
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
  refuse_unphysical(views, path);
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
  std::string text = read_dataset_text(path);
  in.file_digest = sha256(text.data(), text.size());
  in.json = parse_dataset_json(std::move(text), path);  // no second copy of a large file
  in.image_views = image_only_views(in.json.get(), path);
  return in;
}

}  // namespace carm::fit
