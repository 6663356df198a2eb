// The JSON twin of a blob: the same fields under the spec's names, for people and scripts.
// Doubles go through %.17g (cJSON's own printer may shorten them) so that strtod gives the
// stored bits back.
#include <cjson/cJSON.h>

#include <cstdio>

#include "blob/blob_internal.hpp"
#include "util/file_io.hpp"
#include "util/hex.hpp"
#include "util/json_write.hpp"

namespace carm::fit {

using namespace blob_detail;

namespace {

using json::add_exact;
using json::exact_array;

void add_int(cJSON* obj, const char* name, double v) {
  cJSON_AddNumberToObject(obj, name, v);
}

cJSON* mat3_array(const Mat3& m) {  // row-major, as in the blob
  double v[9];
  for (int i = 0; i < 9; ++i) v[i] = m(i / 3, i % 3);
  return exact_array(v, 9);
}
cJSON* vec3_array(const Vec3& x) {
  return exact_array(x.data(), 3);
}

}  // namespace

std::string blob_to_json(const Model& model) {
  const Model m = canonical_model(model);
  const json::Tree root = json::new_object();
  cJSON* r = root.get();
  cJSON_AddStringToObject(r, "format", "carm-model-json");
  const std::string version = "1." + std::to_string(blob_version_minor(m));
  cJSON_AddStringToObject(r, "blob_version", version.c_str());

  cJSON* modl = cJSON_AddObjectToObject(r, "MODL");
  add_int(modl, "model_kind", static_cast<double>(m.kind));
  cJSON_AddStringToObject(modl, "model_kind_name", model_kind_name(m.kind));
  add_int(modl, "flags", m.flags);
  add_int(modl, "image_width", m.image_width);
  add_int(modl, "image_height", m.image_height);
  add_exact(modl, "pixel_pitch_mm", m.pixel_pitch_mm);

  if (needs_kine(m.kind)) {
    cJSON* kine = cJSON_AddObjectToObject(r, "KINE");
    cJSON_AddItemToObject(kine, "E0_R", mat3_array(m.kin.E0_R));
    cJSON_AddItemToObject(kine, "E0_t", vec3_array(m.kin.E0_t));
    add_exact(kine, "r", m.kin.r);
    cJSON_AddItemToObject(kine, "a", vec3_array(m.kin.a));
    cJSON_AddItemToObject(kine, "p", vec3_array(m.kin.p));
    cJSON_AddItemToObject(kine, "Eac_R", mat3_array(m.kin.Eac));
    cJSON* intr = cJSON_AddObjectToObject(r, "INTR");
    add_int(intr, "focal_kind", static_cast<double>(m.focal_kind));
    if (m.focal_kind == FocalKind::Fixed) {
      cJSON_AddStringToObject(intr, "focal_kind_name", "FIXED");
      add_exact(intr, "f_px", m.f_px);
      add_exact(intr, "sid_cal_mm", m.sid_cal_mm);
    } else {
      cJSON_AddStringToObject(intr, "focal_kind_name", "LINEAR_SID");
      add_exact(intr, "k_px_per_mm", m.k_px_per_mm);
      add_exact(intr, "delta_mm", m.delta_mm);
    }
  }

  if (needs_ppol(m.kind)) {
    cJSON* ppol = cJSON_AddObjectToObject(r, "PPOL");
    add_int(ppol, "deg_u", m.u0_poly.degree);
    add_int(ppol, "deg_v", m.v0_poly.degree);
    add_exact(ppol, "alpha_c", m.u0_poly.alpha_c);
    add_exact(ppol, "alpha_s", m.u0_poly.alpha_s);
    add_exact(ppol, "beta_c", m.u0_poly.beta_c);
    add_exact(ppol, "beta_s", m.u0_poly.beta_s);
    cJSON_AddItemToObject(
        ppol, "a_j", exact_array(m.u0_poly.coef.data(), static_cast<int>(m.u0_poly.coef.size())));
    cJSON_AddItemToObject(
        ppol, "b_j", exact_array(m.v0_poly.coef.data(), static_cast<int>(m.v0_poly.coef.size())));
  }

  const Domain& d = m.domain;
  cJSON* domn = cJSON_AddObjectToObject(r, "DOMN");
  add_exact(domn, "alpha_min_deg", d.alpha_min_deg);
  add_exact(domn, "alpha_max_deg", d.alpha_max_deg);
  add_exact(domn, "beta_min_deg", d.beta_min_deg);
  add_exact(domn, "beta_max_deg", d.beta_max_deg);
  add_exact(domn, "sid_min_mm", d.sid_min_mm);
  add_exact(domn, "sid_max_mm", d.sid_max_mm);
  add_exact(domn, "angle_tol_deg", d.angle_tol_deg);
  add_exact(domn, "sid_tol_mm", d.sid_tol_mm);
  add_int(domn, "n_views", static_cast<double>(d.views.size()));
  json::add_array(domn, "views", d.views, [](const ViewKey& v) {
    const double row[3] = {v.alpha_deg, v.beta_deg, v.sid_mm};
    return exact_array(row, 3);
  });

  if (needs_flex(m.kind)) {
    const FlexTerms& f = m.flex;
    cJSON* flex = cJSON_AddObjectToObject(r, "FLEX");
    add_int(flex, "basis_kind", static_cast<double>(f.basis.kind));
    cJSON_AddStringToObject(flex, "basis_kind_name",
                            f.basis.kind == FlexBasisKind::Poly ? "POLY" : "GRAVITY");
    add_int(flex, "order", f.basis.order);
    add_exact(flex, "alpha_c", f.basis.alpha_c);
    add_exact(flex, "alpha_s", f.basis.alpha_s);
    add_exact(flex, "beta_c", f.basis.beta_c);
    add_exact(flex, "beta_s", f.basis.beta_s);
    cJSON_AddItemToObject(flex, "gravity_ref", vec3_array(f.basis.gravity_ref));
    cJSON_AddItemToObject(flex, "gravity_axis", vec3_array(f.basis.gravity_axis));
    cJSON* counts = cJSON_AddObjectToObject(flex, "n_coef");
    cJSON* coef = cJSON_AddObjectToObject(flex, "coef");
    for (int ch = 0; ch < kFlexChannels; ++ch) {
      add_int(counts, flex_channel_name(ch), static_cast<double>(f.coef[ch].size()));
      cJSON_AddItemToObject(coef, flex_channel_name(ch),
                            exact_array(f.coef[ch].data(), static_cast<int>(f.coef[ch].size())));
    }
  }

  if (needs_view(m.kind)) {
    cJSON* view = cJSON_AddObjectToObject(r, "VIEW");
    const bool m1 = m.kind == ModelKind::M1;
    add_int(view, "n_rows", static_cast<double>(d.views.size()));
    add_int(view, "n_cols", m1 ? 2 : 15);
    cJSON* rows = cJSON_AddArrayToObject(view, "rows");
    for (std::size_t i = 0; i < d.views.size(); ++i) {
      cJSON* row = cJSON_CreateObject();
      if (m1) {
        add_exact(row, "u0", m.view_pp[i].x());
        add_exact(row, "v0", m.view_pp[i].y());
      } else {
        const PerViewCamera& c = m.view_cams[i];
        add_exact(row, "f", c.f);
        add_exact(row, "u0", c.u0);
        add_exact(row, "v0", c.v0);
        cJSON_AddItemToObject(row, "R", mat3_array(c.R));
        cJSON_AddItemToObject(row, "t", vec3_array(c.t));
      }
      cJSON_AddItemToArray(rows, row);
    }
  }

  const Metadata& md = m.meta;
  cJSON* meta = cJSON_AddObjectToObject(r, "META");
  // An integer as text: exact for every i64, where a JSON double would round past 2^53.
  cJSON_AddItemToObject(meta, "created_unix_s",
                        cJSON_CreateRaw(std::to_string(md.created_unix_s).c_str()));
  cJSON_AddStringToObject(meta, "dataset_sha256", to_hex(md.dataset_sha256.data(), 32).c_str());
  add_exact(meta, "rms_px", md.rms_px);
  add_exact(meta, "mean_px", md.mean_px);
  add_exact(meta, "max_px", md.max_px);
  add_int(meta, "n_points", md.n_points);
  add_int(meta, "n_rejected", md.n_rejected);
  add_int(meta, "seed", md.seed);
  cJSON_AddStringToObject(meta, "device", md.device.c_str());
  cJSON_AddStringToObject(meta, "phantom", md.phantom.c_str());
  cJSON_AddStringToObject(meta, "fitter_version", md.fitter_version.c_str());

  return json::print(r, "cannot print the model JSON: out of memory");
}

void write_model_files(const Model& m, const std::string& carm_path) {
  const std::string ext = ".carm";
  if (carm_path.size() <= ext.size() ||
      carm_path.compare(carm_path.size() - ext.size(), ext.size(), ext) != 0)
    throw std::invalid_argument("model output '" + carm_path +
                                "' must end in .carm (its twin gets .json)");
  const std::string json_path = carm_path.substr(0, carm_path.size() - ext.size()) + ".json";
  // Both are built in memory first, so a bad model writes nothing.
  const std::vector<std::uint8_t> blob = encode_blob(m);
  const std::string json = blob_to_json(m);
  write_files_atomic(
      {{carm_path, blob}, {json_path, std::vector<std::uint8_t>(json.begin(), json.end())}});
}

}  // namespace carm::fit
