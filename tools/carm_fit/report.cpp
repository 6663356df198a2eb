#include "report.hpp"

#include <cjson/cJSON.h>

#include <cmath>
#include <cstdio>
#include <memory>
#include <sstream>

namespace carm::fit {

namespace {

// cJSON prints non-finite numbers as null, which is what the report wants for "unknown".
void num(cJSON* o, const char* key, double v) { cJSON_AddNumberToObject(o, key, v); }

void truth_json(cJSON* parent, const char* key, const TruthSummary& t, const std::string& path,
                bool per_view) {
  cJSON* o = cJSON_AddObjectToObject(parent, key);
  if (!path.empty()) cJSON_AddStringToObject(o, "path", path.c_str());
  cJSON_AddStringToObject(o, "metric",
                          "mean px distance between the true and fitted projections of a "
                          "5x5x5 lattice spanning +-100 mm around the isocentre");
  num(o, "mean_px", t.mean_px);
  num(o, "max_px", t.max_px);
  num(o, "worst_view_mean_px", t.worst_view_mean_px);
  cJSON_AddNumberToObject(o, "n_views", static_cast<double>(t.views.size()));
  if (!per_view) return;
  cJSON* arr = cJSON_AddArrayToObject(o, "views");
  for (const ViewTruthError& v : t.views) {
    cJSON* r = cJSON_CreateObject();
    num(r, "alpha_deg", v.alpha_deg);
    num(r, "beta_deg", v.beta_deg);
    num(r, "sid_mm", v.sid_mm);
    num(r, "mean_px", v.mean_px);
    num(r, "max_px", v.max_px);
    cJSON_AddItemToArray(arr, r);
  }
}

std::string fmt(const char* f, double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, f, v);
  return buf;
}

}  // namespace

std::string report_json(const FitResult& fit, const ReportContext& ctx) {
  std::unique_ptr<cJSON, void (*)(cJSON*)> root(cJSON_CreateObject(), cJSON_Delete);
  cJSON* o = root.get();
  cJSON_AddStringToObject(o, "format", "carm-fit-report");
  cJSON_AddNumberToObject(o, "version", 1);
  cJSON_AddStringToObject(o, "model", model_kind_name(fit.model.kind));
  num(o, "rms_px", fit.rms_px);
  num(o, "mean_px", fit.mean_px);
  num(o, "max_px", fit.max_px);
  cJSON_AddNumberToObject(o, "n_points", fit.n_points);
  cJSON_AddNumberToObject(o, "n_params", fit.n_params);
  cJSON_AddNumberToObject(o, "n_rejected", static_cast<double>(fit.rejected.size()));

  cJSON* views = cJSON_AddArrayToObject(o, "views");
  for (const ViewReport& v : fit.views) {
    cJSON* r = cJSON_CreateObject();
    cJSON_AddNumberToObject(r, "dataset_index", v.dataset_index);
    num(r, "alpha_deg", v.alpha_deg);
    num(r, "beta_deg", v.beta_deg);
    num(r, "sid_mm", v.sid_mm);
    cJSON_AddNumberToObject(r, "n_points", v.n_points);
    cJSON_AddNumberToObject(r, "n_rejected", v.n_rejected);
    num(r, "mean_px", v.mean_px);
    num(r, "max_px", v.max_px);
    cJSON_AddItemToArray(views, r);
  }

  cJSON* log = cJSON_AddArrayToObject(o, "iterations");
  for (const IterationLog& it : fit.log) {
    cJSON* r = cJSON_CreateObject();
    cJSON_AddStringToObject(r, "stage", it.stage.c_str());
    cJSON_AddNumberToObject(r, "iteration", it.iteration);
    num(r, "cost", it.cost);
    num(r, "rms_px", it.rms_px);
    num(r, "lambda", it.lambda);
    num(r, "step_norm", it.step_norm);
    cJSON_AddItemToArray(log, r);
  }

  cJSON* params = cJSON_AddArrayToObject(o, "parameters");
  for (const ParamReport& p : fit.params) {
    cJSON* r = cJSON_CreateObject();
    cJSON_AddStringToObject(r, "name", p.name.c_str());
    num(r, "value", p.value);
    num(r, "sigma", p.sigma);
    cJSON_AddBoolToObject(r, "held", p.held);
    cJSON_AddStringToObject(r, "why", p.why.c_str());
    cJSON_AddItemToArray(params, r);
  }

  cJSON* rej = cJSON_AddArrayToObject(o, "rejected");
  for (const Rejection& x : fit.rejected) {
    cJSON* r = cJSON_CreateObject();
    cJSON_AddNumberToObject(r, "dataset_index", x.dataset_index);
    cJSON_AddNumberToObject(r, "point_id", x.point_id);
    num(r, "residual_px", x.residual_px);
    cJSON_AddItemToArray(rej, r);
  }

  cJSON* axis = cJSON_AddArrayToObject(o, "axis_check");
  for (const AxisCheckRow& a : fit.axis_check) {
    cJSON* r = cJSON_CreateObject();
    cJSON_AddNumberToObject(r, "dataset_index", a.dataset_index);
    num(r, "alpha_deg", a.alpha_deg);
    num(r, "beta_deg", a.beta_deg);
    num(r, "alpha_angle_err_deg", a.alpha_angle_err_deg);
    num(r, "beta_angle_err_deg", a.beta_angle_err_deg);
    // -1 in the engine's struct: the angle was 0, so the view carries no axis.
    if (a.alpha_axis_err_deg >= 0) num(r, "alpha_axis_err_deg", a.alpha_axis_err_deg);
    else cJSON_AddNullToObject(r, "alpha_axis_err_deg");
    if (a.beta_axis_err_deg >= 0) num(r, "beta_axis_err_deg", a.beta_axis_err_deg);
    else cJSON_AddNullToObject(r, "beta_axis_err_deg");
    cJSON_AddItemToArray(axis, r);
  }

  cJSON* cv = cJSON_AddArrayToObject(o, "cross_validation");
  for (const CvRow& c : fit.cv) {
    cJSON* r = cJSON_CreateObject();
    cJSON_AddNumberToObject(r, "deg_u", c.deg_u);
    cJSON_AddNumberToObject(r, "deg_v", c.deg_v);
    num(r, "heldout_mean_px", c.heldout_mean_px);
    num(r, "heldout_rms_px", c.heldout_rms_px);
    cJSON_AddItemToArray(cv, r);
  }

  cJSON* unc = cJSON_AddArrayToObject(o, "uncertainty");
  for (const UncertaintyRow& u : fit.uncertainty) {
    cJSON* r = cJSON_CreateObject();
    num(r, "alpha_deg", u.alpha_deg);
    num(r, "beta_deg", u.beta_deg);
    num(r, "sid_mm", u.sid_mm);
    cJSON_AddBoolToObject(r, "inside_domain", u.inside_domain);
    num(r, "rms_px", u.rms_px);
    num(r, "max_px", u.max_px);
    cJSON_AddItemToArray(unc, r);
  }

  cJSON* notes = cJSON_AddArrayToObject(o, "notes");
  for (const std::string& n : fit.notes) cJSON_AddItemToArray(notes, cJSON_CreateString(n.c_str()));

  cJSON_AddNumberToObject(o, "seed", ctx.seed);
  cJSON* ds = cJSON_AddObjectToObject(o, "dataset");
  cJSON_AddStringToObject(ds, "path", ctx.dataset_path.c_str());
  cJSON_AddStringToObject(ds, "sha256", ctx.dataset_sha256_hex.c_str());
  cJSON* warn = cJSON_AddArrayToObject(ds, "warnings");
  for (const std::string& w : ctx.dataset_warnings)
    cJSON_AddItemToArray(warn, cJSON_CreateString(w.c_str()));
  num(o, "seconds", fit.seconds);
  num(o, "total_seconds", ctx.total_seconds);

  cJSON* bl = cJSON_AddObjectToObject(o, "baselines");
  for (const Baseline& b : ctx.baselines) {
    cJSON* r = cJSON_AddObjectToObject(bl, b.name.c_str());
    cJSON_AddBoolToObject(r, "ran", b.ran);
    if (!b.ran) {
      cJSON_AddStringToObject(r, "error", b.error.c_str());
      continue;
    }
    num(r, "rms_px", b.rms_px);
    num(r, "mean_px", b.mean_px);
    num(r, "max_px", b.max_px);
    cJSON_AddNumberToObject(r, "n_points", b.n_points);
    cJSON_AddNumberToObject(r, "n_params", b.n_params);
    num(r, "seconds", b.seconds);
    if (b.truth) truth_json(r, "truth", *b.truth, "", false);
  }

  if (ctx.truth) {
    truth_json(o, "truth", *ctx.truth, ctx.truth_path, true);
    if (ctx.truth_holdout && !ctx.truth_holdout->views.empty())
      truth_json(cJSON_GetObjectItemCaseSensitive(o, "truth"), "heldout", *ctx.truth_holdout, "",
                 true);
  }

  cJSON* files = cJSON_AddObjectToObject(o, "files");
  cJSON_AddStringToObject(files, "blob", ctx.blob_path.c_str());
  cJSON_AddStringToObject(files, "json", ctx.json_path.c_str());
  cJSON_AddStringToObject(o, "fitter_version", ctx.fitter_version.c_str());

  char* text = cJSON_Print(o);
  if (!text) throw std::runtime_error("report: out of memory while printing the JSON");
  std::string s(text);
  cJSON_free(text);
  s += '\n';
  return s;
}

std::string summary_text(const FitResult& fit, const ReportContext& ctx,
                         const std::string& report_path) {
  std::ostringstream os;
  int n_held = 0;
  std::string held;
  for (const ParamReport& p : fit.params)
    if (p.held) {
      held += (n_held++ ? ", " : "") + p.name;
    }
  os << "model      " << model_kind_name(fit.model.kind) << " (" << fit.n_params
     << " parameters)\n";
  os << "views      " << fit.views.size() << ", points " << fit.n_points << ", rejected "
     << fit.rejected.size() << "\n";
  os << "residual   rms " << fmt("%.3f", fit.rms_px) << " px, mean " << fmt("%.3f", fit.mean_px)
     << " px, max " << fmt("%.3f", fit.max_px) << " px\n";
  os << "held       " << (n_held ? held : std::string("none")) << "\n";
  for (const Baseline& b : ctx.baselines) {
    os << (b.name == "dumay" ? "dumay      " : "per-view   ");
    if (!b.ran) {
      os << "not fitted: " << b.error << "\n";
      continue;
    }
    os << "rms " << fmt("%.3f", b.rms_px) << " px, mean " << fmt("%.3f", b.mean_px) << " px";
    if (b.name == "dumay" && fit.mean_px > 0)
      os << " (" << fmt("%.1f", b.mean_px / fit.mean_px) << "x the " << model_kind_name(fit.model.kind)
         << " mean)";
    if (b.truth) os << "; vs truth mean " << fmt("%.3f", b.truth->mean_px) << " px";
    os << "\n";
  }
  if (ctx.truth)
    os << "truth      mean " << fmt("%.4f", ctx.truth->mean_px) << " px, worst view mean "
       << fmt("%.4f", ctx.truth->worst_view_mean_px) << " px, max "
       << fmt("%.4f", ctx.truth->max_px) << " px over " << ctx.truth->views.size()
       << " calibrated views (200 mm lattice at the isocentre)\n";
  if (ctx.truth_holdout && !ctx.truth_holdout->views.empty())
    os << "held out   mean " << fmt("%.4f", ctx.truth_holdout->mean_px) << " px, worst view mean "
       << fmt("%.4f", ctx.truth_holdout->worst_view_mean_px) << " px over "
       << ctx.truth_holdout->views.size() << " held-out views of the truth file\n";
  os << "wrote      " << ctx.blob_path << ", " << ctx.json_path << ", " << report_path << "\n";
  return os.str();
}

}  // namespace carm::fit
