#include "check_report.hpp"

#include "plot/svg_page.hpp"
#include "util/json_write.hpp"

#include <cjson/cJSON.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace carm::fit {

namespace {

using namespace plot;

constexpr const char* kMmFormula =
    "mm = px * d / f: d the distance from the view's source to the model's isocentre (mm), "
    "f its focal length (px); = px * pixel pitch / magnification at the isocentre";

void num(cJSON* o, const char* key, double v) { cJSON_AddNumberToObject(o, key, v); }

void limit(cJSON* o, const char* key, double v) {
  if (std::isfinite(v)) num(o, key, v);
  else cJSON_AddNullToObject(o, key);
}

// The residual figures every level of the report has.
void figures(cJSON* o, std::size_t n_points, double mean, double rms, double max) {
  num(o, "n_points", static_cast<double>(n_points));
  num(o, "mean_px", mean);
  num(o, "rms_px", rms);
  num(o, "max_px", max);
}

// Per-view bars: rms (bar), mean (dot) and max (tick), against the warn and fail limits.
void view_bars(Page& pg, const CheckResult& r, const CheckContext& ctx) {
  pg.heading("Residual per view against the model");
  double top = ctx.limits.fail_px;
  for (const ViewCheck& v : r.views)
    if (std::isfinite(v.max_px)) top = std::max(top, v.max_px);
  Axis y{0, nice_ceil(top * 1.05), pg.y + 230, pg.y + 20};
  const double left = kMargin + 60, right = kMargin + kContentW - 10;
  const double n = static_cast<double>(r.views.size());
  Axis x{0, n, left, right};
  frame(pg.svg, x, y, {}, nice_ticks(y.lo, y.hi, 5), "view (alpha, beta, SID)", "px");
  for (std::size_t i = 0; i < r.views.size(); ++i) {
    const ViewCheck& v = r.views[i];
    const double cx = x.at(i + 0.5), w = std::min(40.0, 0.6 * (right - left) / n);
    const std::string tip = "view " + std::to_string(v.index) + ": rms " + sig(v.rms_px) +
                            " px, mean " + sig(v.mean_px) + ", max " + sig(v.max_px);
    pg.svg.raw("<g class=\"view\"><title>" + xml_escape(tip) + "</title>\n");
    pg.svg.rect(cx - w / 2, y.at(v.rms_px), w, y.at(0) - y.at(v.rms_px), kPalette[0]);
    pg.svg.line(cx - w / 2, y.at(v.max_px), cx + w / 2, y.at(v.max_px), kPalette[1], 2);
    marker(pg.svg, 0, cx, y.at(v.mean_px), kPalette[2], 3.5, "mean", "");
    pg.svg.raw("</g>\n");
    pg.svg.text(cx, y.p0 + 15, label(v.alpha_deg) + ", " + label(v.beta_deg) + ", " +
                                   label(v.sid_mm), 9, "middle");
  }
  for (const auto& [value, name, colour] :
       {std::tuple{ctx.limits.warn_px, "warn", "#E69F00"}, std::tuple{ctx.limits.fail_px, "fail", "#D55E00"}}) {
    pg.svg.line(left, y.at(value), right, y.at(value), colour, 1.2, "stroke-dasharray=\"6 3\"");
    pg.svg.text(right - 2, y.at(value) - 3, std::string(name) + " " + sig(value) + " px", 9, "end");
  }
  pg.y = y.p0 + 40;
  pg.say("bar: rms; dot: mean; red tick: max. Dashed: the --warn-px and --fail-px limits on the "
         "worst view's rms.", 10);
}

// Every residual vector as a point (du, dv), one colour per view.
void residual_scatter(Page& pg, const CheckResult& r) {
  pg.heading("Residuals (observed - model), px");
  double m = 0;
  for (const ViewCheck& v : r.views)
    for (const Eigen::Vector2d& e : v.residuals)
      if (e.allFinite()) m = std::max(m, e.cwiseAbs().maxCoeff());
  m = nice_ceil(m * 1.05);
  const double side = 300, left = kMargin + 60;
  Axis x{-m, m, left, left + side}, y{-m, m, pg.y + 20 + side, pg.y + 20};
  frame(pg.svg, x, y, nice_ticks(-m, m, 4), nice_ticks(-m, m, 4), "du, px", "dv, px");
  for (std::size_t i = 0; i < r.views.size(); ++i) {
    const char* colour = kPalette[i % kPaletteN];
    for (const Eigen::Vector2d& e : r.views[i].residuals)
      if (e.allFinite())
        pg.svg.raw("<circle cx=\"" + c(x.at(e.x())) + "\" cy=\"" + c(y.at(e.y())) +
                   "\" r=\"1.4\" fill=\"" + colour + "\" fill-opacity=\"0.6\"/>\n");
    pg.svg.text(left + side + 20, pg.y + 30 + 14 * i,
                "view " + std::to_string(r.views[i].index) + " (" + label(r.views[i].alpha_deg) +
                    ", " + label(r.views[i].beta_deg) + ")",
                10, "start", std::string("fill=\"") + colour + "\"");
  }
  pg.y += side + 60;
}

}  // namespace

std::string check_report_json(const CheckResult& r, const CheckContext& ctx) {
  const json::Tree root = json::new_object();
  cJSON* o = root.get();
  cJSON_AddStringToObject(o, "format", "carm-check-report");
  cJSON_AddNumberToObject(o, "version", 1);
  cJSON_AddStringToObject(o, "tool", ctx.tool_version.c_str());
  cJSON_AddStringToObject(o, "model", ctx.model_path.c_str());
  cJSON_AddStringToObject(o, "model_kind", ctx.model_kind.c_str());
  cJSON_AddStringToObject(o, "input", ctx.input_path.c_str());
  cJSON_AddStringToObject(o, "verdict", verdict_name(r.verdict));
  cJSON_AddStringToObject(o, "verdict_reason", r.verdict_reason.c_str());
  cJSON* lim = cJSON_AddObjectToObject(o, "thresholds");
  cJSON_AddStringToObject(lim, "judged", "the worst view's rms residual");
  limit(lim, "warn_px", ctx.limits.warn_px);
  limit(lim, "fail_px", ctx.limits.fail_px);
  limit(lim, "warn_mm", ctx.limits.warn_mm);
  limit(lim, "fail_mm", ctx.limits.fail_mm);
  cJSON* all = cJSON_AddObjectToObject(o, "overall");
  num(all, "n_views", static_cast<double>(r.views.size()));
  figures(all, r.n_points, r.mean_px, r.rms_px, r.max_px);
  num(all, "rms_mm_at_isocentre", r.rms_mm);
  num(all, "worst_view_rms_px", r.worst_view_rms_px);
  num(all, "worst_view_rms_mm_at_isocentre", r.worst_view_rms_mm);
  cJSON_AddStringToObject(all, "mm_formula", kMmFormula);
  num(all, "pixel_pitch_mm", ctx.pixel_pitch_mm);
  cJSON_AddItemToObject(all, "isocentre_mm", json::exact_array(r.isocentre.data(), 3));
  cJSON* b = cJSON_AddObjectToObject(o, "board_pose");
  cJSON_AddStringToObject(b, "meaning", "board -> model world: X_w = R X_board + t");
  const Eigen::Matrix<double, 3, 3, Eigen::RowMajor> R = r.board.pose.R;
  cJSON_AddItemToObject(b, "R", json::exact_array(R.data(), 9));
  cJSON_AddItemToObject(b, "t_mm", json::exact_array(r.board.pose.t.data(), 3));
  num(b, "init_view", r.board.init_view >= 0 ? static_cast<double>(r.views[r.board.init_view].index) : -1);
  num(b, "initial_rms_px", r.board.initial_rms_px);
  num(b, "iterations", r.board.iterations);
  cJSON_AddBoolToObject(b, "converged", r.board.converged);
  json::add_object_array(o, "views", r.views, [](cJSON* v, const ViewCheck& vc) {
    num(v, "index", static_cast<double>(vc.index));
    num(v, "alpha_deg", vc.alpha_deg);
    num(v, "beta_deg", vc.beta_deg);
    num(v, "sid_mm", vc.sid_mm);
    figures(v, vc.n_points, vc.mean_px, vc.rms_px, vc.max_px);
    num(v, "mm_per_px_at_isocentre", vc.mm_per_px);
    num(v, "rms_mm_at_isocentre", vc.rms_mm);
    cJSON_AddBoolToObject(v, "outside_domain", vc.outside_domain);
  });
  json::add_string_array(o, "notes", r.notes);
  return json::print(o, "carm-check: out of memory while printing the report");
}

std::string check_report_svg(const CheckResult& r, const CheckContext& ctx) {
  Page pg;
  pg.y += 10;
  const std::string title = "carm-check " + ctx.model_path + " " + ctx.input_path;
  pg.svg.text(kMargin, pg.y, title, 18, "start", "font-weight=\"bold\" class=\"title\"");
  pg.y += 8;
  const char* colour = r.verdict == Verdict::Pass ? "#009E73" : r.verdict == Verdict::Warn ? "#E69F00" : "#D55E00";
  pg.say(std::string("verdict: ") + verdict_name(r.verdict) + " (" + r.verdict_reason + ")", 13,
         std::string("font-weight=\"bold\" class=\"verdict\" fill=\"") + colour + "\"");
  pg.say(std::to_string(r.views.size()) + " views, " + std::to_string(r.n_points) +
             " points: rms " + sig(r.rms_px) + " px, mean " + sig(r.mean_px) + " px, max " +
             sig(r.max_px) + " px; rms " + sig(r.rms_mm) + " mm at the isocentre", 11);
  pg.say(std::string("One board pose for all views (6 parameters, ") + std::to_string(r.board.iterations) +
             " LM iterations from view " + std::to_string(r.views[r.board.init_view].index) +
             "'s PnP, rms " + sig(r.board.initial_rms_px) + " px there). " + kMmFormula + ".", 10);
  view_bars(pg, r, ctx);
  residual_scatter(pg, r);
  if (!r.notes.empty()) {
    pg.heading("Notes");
    for (const std::string& n : r.notes) pg.say("\u2022 " + n, 10);
  }
  return page_document(pg, title);
}

std::string check_summary_text(const CheckResult& r) {
  std::string s;
  char line[256];
  for (const ViewCheck& v : r.views) {
    std::snprintf(line, sizeof line,
                  "view %3zu  alpha %7.2f beta %7.2f sid %7.1f  %4zu pts  mean %.3f rms %.3f max "
                  "%.3f px  rms %.3f mm%s\n",
                  v.index, v.alpha_deg, v.beta_deg, v.sid_mm, v.n_points, v.mean_px, v.rms_px,
                  v.max_px, v.rms_mm, v.outside_domain ? "  (outside the domain)" : "");
    s += line;
  }
  std::snprintf(line, sizeof line,
                "overall   %zu views, %zu pts  mean %.3f rms %.3f max %.3f px  rms %.3f mm at the "
                "isocentre\n",
                r.views.size(), r.n_points, r.mean_px, r.rms_px, r.max_px, r.rms_mm);
  s += line;
  s += std::string("verdict   ") + verdict_name(r.verdict) + ": " + r.verdict_reason + "\n";
  return s;
}

}  // namespace carm::fit
