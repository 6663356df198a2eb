#include "truth/truth_write.hpp"

#include "util/json_write.hpp"

#include <cjson/cJSON.h>

#include <stdexcept>

namespace carm::fit {

namespace {

using json::add_exact;
using json::exact_number;

cJSON* matrix_json(const Mat34& m) {
  cJSON* rows = cJSON_CreateArray();
  for (int i = 0; i < 3; ++i) {
    cJSON* row = cJSON_CreateArray();
    for (int j = 0; j < 4; ++j) cJSON_AddItemToArray(row, exact_number(m(i, j)));
    cJSON_AddItemToArray(rows, row);
  }
  return rows;
}

cJSON* views_json(const std::vector<TruthFileView>& views) {
  cJSON* array = cJSON_CreateArray();
  for (std::size_t j = 0; j < views.size(); ++j) {
    const TruthView& v = views[j].view;
    cJSON* o = cJSON_CreateObject();
    add_exact(o, "index", static_cast<double>(j));
    add_exact(o, "alpha_deg", v.alpha_deg);
    add_exact(o, "beta_deg", v.beta_deg);
    add_exact(o, "sid_mm", v.sid_mm);
    cJSON_AddStringToObject(o, "setup", v.plate_on_detector ? "plate-on-detector" : "motion");
    cJSON_AddItemToObject(o, "P", matrix_json(v.P));
    add_exact(o, "f_px", v.f_px);
    add_exact(o, "u0_px", v.u0_px);
    add_exact(o, "v0_px", v.v0_px);
    if (views[j].members) views[j].members(o);
    cJSON_AddItemToArray(array, o);
  }
  return array;
}

void add_view_set(cJSON* object, const TruthViewSet& set) {
  if (set.members) set.members(object);
  cJSON_AddItemToObject(object, "views", views_json(set.views));
  cJSON_AddItemToObject(object, "omitted_views", views_json(set.omitted));
}

// cJSON prints 15 significant digits where they come back "close enough": every number of
// a parsed tree becomes exact %.17g text again.
void make_numbers_exact(cJSON* item) {
  for (cJSON* child = item->child; child;) {
    cJSON* next = child->next;
    if (cJSON_IsNumber(child)) {
      cJSON* exact = exact_number(child->valuedouble);
      exact->string = child->string;  // the key moves with it (cJSON frees it once)
      child->string = nullptr;
      cJSON_ReplaceItemViaPointer(item, child, exact);
    } else {
      make_numbers_exact(child);
    }
    child = next;
  }
}

// Moves the members of `text` (JSON object members, without the braces) into `root`.
void add_tail(cJSON* root, const std::string& text) {
  const std::string object = "{" + text + "}";
  const char* end = nullptr;
  json::Tree parsed(cJSON_ParseWithOpts(object.c_str(), &end, 1));
  if (!parsed || !cJSON_IsObject(parsed.get()))
    throw std::invalid_argument("truth file: a closing member is not JSON object members: " +
                                text.substr(0, 80));
  make_numbers_exact(parsed.get());
  while (cJSON* member = parsed->child) {
    if (cJSON_GetObjectItemCaseSensitive(root, member->string))
      throw std::invalid_argument(std::string("truth file: the closing member \"") +
                                  member->string + "\" is already in the file");
    cJSON_AddItemToObject(root, member->string,
                          cJSON_DetachItemViaPointer(parsed.get(), member));
  }
}

}  // namespace

std::string truth_file_json(const TruthFile& file) {
  const std::string& f = file.format;
  if (f.size() < 6 || f.compare(f.size() - 6, 6, "-truth") != 0)
    throw std::invalid_argument("truth file: format \"" + f + "\" does not end in \"-truth\"");
  json::Tree root = json::new_object();
  cJSON* r = root.get();
  cJSON_AddStringToObject(r, "format", f.c_str());
  add_exact(r, "version", 1);
  if (file.head) file.head(r);
  add_view_set(r, file.views);
  if (file.holdout) add_view_set(cJSON_AddObjectToObject(r, "holdout"), *file.holdout);
  for (const std::string& members : file.tail) add_tail(r, members);
  return json::print(r, "truth_file_json: out of memory");
}

}  // namespace carm::fit
