#include "angles_from.hpp"

#include <cjson/cJSON.h>

#include "dataset/dataset.hpp"
#include "dataset_input.hpp"

namespace carm::fit {

AnglesSource read_angles_source(const std::string& path) {
  DatasetInput in = read_dataset_input(path);
  AnglesSource out;
  if (in.image_views.empty()) {  // views with points: the full reader checks everything
    const Dataset d = dataset_from_json(*in.json, path);
    for (const DatasetView& v : d.views) out.views.push_back({v.image, v.alpha_deg, v.beta_deg, v.sid_mm});
    out.pixel_spacing_mm = d.pixel_spacing_mm;
    return out;
  }
  for (const ImageView& v : in.image_views)
    out.views.push_back({v.file, v.alpha_deg, v.beta_deg, v.sid_mm});
  const cJSON* image = cJSON_GetObjectItemCaseSensitive(in.json.get(), "image");
  const cJSON* pitch = cJSON_GetObjectItemCaseSensitive(image, "pixel_spacing_mm");
  if (cJSON_IsNumber(pitch) && pitch->valuedouble > 0) out.pixel_spacing_mm = pitch->valuedouble;
  return out;
}

}  // namespace carm::fit
