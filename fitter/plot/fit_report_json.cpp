#include "plot/fit_report_json.hpp"

#include "plot/flex_terms.hpp"
#include "util/decimals.hpp"
#include "util/json_write.hpp"

#include <cjson/cJSON.h>

#include <cmath>
#include <cstdio>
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
  json::add_object_array(o, "views", t.views, [](cJSON* r, const ViewTruthError& v) {
    num(r, "alpha_deg", v.alpha_deg);
    num(r, "beta_deg", v.beta_deg);
    num(r, "sid_mm", v.sid_mm);
    num(r, "mean_px", v.mean_px);
    num(r, "max_px", v.max_px);
  });
}

// -1 in the engine's struct: the angle was 0, so the view carries no axis.
void axis_error(cJSON* o, const char* key, double err_deg) {
  if (err_deg >= 0)
    num(o, key, err_deg);
  else
    cJSON_AddNullToObject(o, key);
}

// The flex terms as a structured block (docs/usage.md, "The report's flex fields"): the
// basis, then per channel its coefficients by term name with the parameter table's sigma
// and hold (null when the table has no row for the term). Values exact (%.17g).
void flex_json(cJSON* parent, const FitResult& fit) {
  if (fit.model.kind != ModelKind::Flex) return;
  const FlexBasis& b = fit.model.flex.basis;
  cJSON* o = cJSON_AddObjectToObject(parent, "flex");
  cJSON_AddStringToObject(o, "basis", flex_basis_name(b.kind));
  cJSON_AddNumberToObject(o, "order", b.order);
  if (b.kind == FlexBasisKind::Poly) {
    num(o, "alpha_c", b.alpha_c);
    num(o, "alpha_s", b.alpha_s);
    num(o, "beta_c", b.beta_c);
    num(o, "beta_s", b.beta_s);
  } else {
    cJSON_AddItemToObject(o, "gravity_ref", json::exact_array(b.gravity_ref.data(), 3));
    cJSON_AddItemToObject(o, "gravity_axis", json::exact_array(b.gravity_axis.data(), 3));
  }
  cJSON* chans = cJSON_AddArrayToObject(o, "channels");
  const std::vector<plot::FlexTermRow> rows = plot::flex_term_rows(fit);
  cJSON* terms = nullptr;
  int channel = -1;
  for (const plot::FlexTermRow& r : rows) {
    if (r.channel != channel) {
      channel = r.channel;
      cJSON* c = cJSON_CreateObject();
      cJSON_AddItemToArray(chans, c);
      cJSON_AddStringToObject(c, "channel", flex_channel_name(channel));
      cJSON_AddStringToObject(c, "unit", plot::flex_channel_unit(channel));
      terms = cJSON_AddArrayToObject(c, "terms");
    }
    cJSON* t = cJSON_CreateObject();
    cJSON_AddItemToArray(terms, t);
    cJSON_AddStringToObject(t, "term", r.term_name.c_str());
    cJSON_AddStringToObject(t, "name", r.name.c_str());
    json::add_exact(t, "value", r.value);  // as the blob's twin has it
    if (r.in_table) {
      num(t, "sigma", r.sigma);
      cJSON_AddBoolToObject(t, "held", r.held);
      if (r.held) cJSON_AddStringToObject(t, "why", r.why.c_str());
    } else {
      cJSON_AddNullToObject(t, "sigma");
      cJSON_AddNullToObject(t, "held");
    }
  }
}

}  // namespace

std::string report_json(const FitResult& fit, const ReportContext& ctx) {
  const json::Tree root = json::new_object();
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
  {
    // The quality gate (docs/model.md): its baseline and verdict; "accepted" only when
    // --accept-poor-fit let a refused fit through.
    cJSON* g = cJSON_AddObjectToObject(o, "quality_gate");
    num(g, "per_view_rms_px", fit.per_view_rms_px);
    cJSON_AddStringToObject(g, "verdict", fit.gate_passed ? "passed" : "accepted");
    if (!fit.gate_passed) cJSON_AddStringToObject(g, "reason", fit.gate_reason.c_str());
  }

  json::add_object_array(o, "views", fit.views, [](cJSON* r, const ViewReport& v) {
    cJSON_AddNumberToObject(r, "dataset_index", v.dataset_index);
    num(r, "alpha_deg", v.alpha_deg);
    num(r, "beta_deg", v.beta_deg);
    num(r, "sid_mm", v.sid_mm);
    cJSON_AddNumberToObject(r, "n_points", v.n_points);
    cJSON_AddNumberToObject(r, "n_rejected", v.n_rejected);
    num(r, "mean_px", v.mean_px);
    num(r, "max_px", v.max_px);
  });

  json::add_object_array(o, "iterations", fit.log, [](cJSON* r, const IterationLog& it) {
    cJSON_AddStringToObject(r, "stage", it.stage.c_str());
    cJSON_AddNumberToObject(r, "iteration", it.iteration);
    num(r, "cost", it.cost);
    num(r, "rms_px", it.rms_px);
    num(r, "lambda", it.lambda);
    num(r, "step_norm", it.step_norm);
  });

  json::add_object_array(o, "parameters", fit.params, [](cJSON* r, const ParamReport& p) {
    cJSON_AddStringToObject(r, "name", p.name.c_str());
    num(r, "value", p.value);
    num(r, "sigma", p.sigma);
    cJSON_AddBoolToObject(r, "held", p.held);
    cJSON_AddStringToObject(r, "why", p.why.c_str());
  });

  json::add_object_array(o, "rejected", fit.rejected, [](cJSON* r, const Rejection& x) {
    cJSON_AddNumberToObject(r, "dataset_index", x.dataset_index);
    cJSON_AddNumberToObject(r, "point_id", x.point_id);
    num(r, "residual_px", x.residual_px);
  });

  json::add_object_array(o, "axis_check", fit.axis_check, [](cJSON* r, const AxisCheckRow& a) {
    cJSON_AddNumberToObject(r, "dataset_index", a.dataset_index);
    num(r, "alpha_deg", a.alpha_deg);
    num(r, "beta_deg", a.beta_deg);
    num(r, "alpha_angle_err_deg", a.alpha_angle_err_deg);
    num(r, "beta_angle_err_deg", a.beta_angle_err_deg);
    axis_error(r, "alpha_axis_err_deg", a.alpha_axis_err_deg);
    axis_error(r, "beta_axis_err_deg", a.beta_axis_err_deg);
  });

  json::add_object_array(o, "cross_validation", fit.cv, [](cJSON* r, const CvRow& c) {
    cJSON_AddNumberToObject(r, "deg_u", c.deg_u);
    cJSON_AddNumberToObject(r, "deg_v", c.deg_v);
    num(r, "heldout_mean_px", c.heldout_mean_px);
    num(r, "heldout_rms_px", c.heldout_rms_px);
  });

  json::add_object_array(o, "flex_cross_validation", fit.flex_cv, [](cJSON* r, const FlexCvRow& c) {
    cJSON_AddStringToObject(r, "candidate", c.candidate.c_str());
    cJSON_AddNumberToObject(r, "n_params", c.n_params);
    num(r, "heldout_mean_px", c.heldout_mean_px);
    num(r, "heldout_rms_px", c.heldout_rms_px);
    cJSON_AddBoolToObject(r, "chosen", c.chosen);
  });

  flex_json(o, fit);

  json::add_object_array(o, "uncertainty", fit.uncertainty, [](cJSON* r, const UncertaintyRow& u) {
    num(r, "alpha_deg", u.alpha_deg);
    num(r, "beta_deg", u.beta_deg);
    num(r, "sid_mm", u.sid_mm);
    cJSON_AddBoolToObject(r, "inside_domain", u.inside_domain);
    num(r, "rms_px", u.rms_px);
    num(r, "max_px", u.max_px);
  });

  json::add_string_array(o, "notes", fit.notes);

  cJSON_AddNumberToObject(o, "seed", ctx.seed);
  cJSON* ds = cJSON_AddObjectToObject(o, "dataset");
  cJSON_AddStringToObject(ds, "path", ctx.dataset_path.c_str());
  cJSON_AddStringToObject(ds, "sha256", ctx.dataset_sha256_hex.c_str());
  json::add_string_array(ds, "warnings", ctx.dataset_warnings);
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

  return json::print(o, "report: out of memory while printing the JSON");
}

std::string summary_text(const FitResult& fit, const ReportContext& ctx) {
  std::ostringstream os;
  int n_held = 0;
  std::string held;
  int flex_held = 0;
  for (const ParamReport& p : fit.params)
    if (p.held && p.name.rfind("flex.", 0) == 0) {
      ++flex_held;  // listed in the report; too many for one line
    } else if (p.held) {
      held += (n_held++ ? ", " : "") + p.name;
    }
  if (flex_held) {
    held += (n_held++ ? ", " : "") + std::to_string(flex_held) + " flex terms";
  }
  os << "model      " << model_kind_name(fit.model.kind) << " (" << fit.n_params
     << " parameters)\n";
  os << "views      " << fit.views.size() << ", points " << fit.n_points << ", rejected "
     << fit.rejected.size() << "\n";
  os << "residual   rms " << decimals(fit.rms_px, 3) << " px, mean " << decimals(fit.mean_px, 3)
     << " px, max " << decimals(fit.max_px, 3) << " px\n";
  os << "held       " << (n_held ? held : std::string("none")) << "\n";
  if (!fit.flex_cv.empty()) {
    // The cross-validation that chose between the rigid chain and the flex bases.
    os << "flex cv    ";
    for (std::size_t i = 0; i < fit.flex_cv.size(); ++i) {
      const FlexCvRow& r = fit.flex_cv[i];
      os << (i ? ", " : "") << r.candidate << " " << decimals(r.heldout_mean_px, 3) << (r.chosen ? "*" : "");
    }
    os << " px held-out mean (* chosen)\n";
  }
  os << "gate       " << (fit.gate_passed ? "passed" : "REFUSED, written by --accept-poor-fit")
     << ": per-view cameras leave " << decimals(fit.per_view_rms_px, 3) << " px rms\n";
  for (const Baseline& b : ctx.baselines) {
    os << (b.name == "dumay" ? "dumay      " : "per-view   ");
    if (!b.ran) {
      os << "not fitted: " << b.error << "\n";
      continue;
    }
    os << "rms " << decimals(b.rms_px, 3) << " px, mean " << decimals(b.mean_px, 3) << " px";
    if (b.name == "dumay" && fit.mean_px > 0)
      os << " (" << decimals(b.mean_px / fit.mean_px, 1) << "x the " << model_kind_name(fit.model.kind)
         << " mean)";
    if (b.truth) os << "; vs truth mean " << decimals(b.truth->mean_px, 3) << " px";
    os << "\n";
  }
  if (ctx.truth)
    os << "truth      mean " << decimals(ctx.truth->mean_px, 4) << " px, worst view mean "
       << decimals(ctx.truth->worst_view_mean_px, 4) << " px, max "
       << decimals(ctx.truth->max_px, 4) << " px over " << ctx.truth->views.size()
       << " calibrated views (200 mm lattice at the isocentre)\n";
  if (ctx.truth_holdout && !ctx.truth_holdout->views.empty())
    os << "held out   mean " << decimals(ctx.truth_holdout->mean_px, 4) << " px, worst view mean "
       << decimals(ctx.truth_holdout->worst_view_mean_px, 4) << " px over "
       << ctx.truth_holdout->views.size() << " held-out views of the truth file\n";
  return os.str();  // main() adds the plots and what OutputSet actually wrote
}

}  // namespace carm::fit
