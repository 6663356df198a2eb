#include "diff_report.hpp"

#include "plot/svg_page.hpp"
#include "util/json_write.hpp"

#include <cjson/cJSON.h>

#include <algorithm>
#include <cstdio>

namespace carm::fit {

namespace {

using namespace plot;

constexpr const char* kMetric =
    "distance between A's and B's projections of a 5x5x5 lattice spanning +-100 mm around A's "
    "isocentre; mm = px * d / f with A's source-isocentre distance d (mm) and focal length f (px)";

void num(cJSON* o, const char* key, double v) { cJSON_AddNumberToObject(o, key, v); }

void cell_json(cJSON* o, const DiffCell& c) {
  num(o, "alpha_deg", c.alpha_deg);
  num(o, "beta_deg", c.beta_deg);
  num(o, "sid_mm", c.sid_mm);
  if (!c.answered) {
    cJSON_AddBoolToObject(o, "answered", false);
    return;
  }
  num(o, "mean_px", c.mean_px);
  num(o, "max_px", c.max_px);
  num(o, "max_mm_at_isocentre", c.max_mm);
}

// One heat map: the cells' max px over (alpha across, beta up), the worst cell outlined.
void heat_map(Page& pg, const DiffSheet& s, const ColourScale& cs, const DiffCell& worst) {
  pg.heading("SID " + label(s.sid_mm) + " mm: max px difference over the lattice");
  const double na = static_cast<double>(s.alphas.size()), nb = static_cast<double>(s.betas.size());
  const double side = 360, left = kMargin + 60, top = pg.y + 20;
  const double cw = side / na, ch = side / nb;
  for (std::size_t i = 0; i < s.alphas.size(); ++i)
    for (std::size_t j = 0; j < s.betas.size(); ++j) {
      const DiffCell& cell = s.cells[i * s.betas.size() + j];
      const double x = left + i * cw, y = top + (nb - 1 - j) * ch;
      const std::string tip = "alpha " + label(cell.alpha_deg) + ", beta " + label(cell.beta_deg) +
                              (cell.answered ? ": max " + sig(cell.max_px) + " px, mean " +
                                                sig(cell.mean_px) + " px, " + sig(cell.max_mm) + " mm"
                                          : ": not answered by both models");
      const std::string fill = cell.answered ? hex(viridis(cs.t(cell.max_px))) : "#cccccc";
      pg.svg.raw("<rect class=\"cell\" x=\"" + c(x) + "\" y=\"" + c(y) + "\" width=\"" + c(cw + 0.3) +
                 "\" height=\"" + c(ch + 0.3) + "\" fill=\"" + fill + "\"><title>" + xml_escape(tip) +
                 "</title></rect>\n");
      if (cell.answered && cell.sid_mm == worst.sid_mm && cell.alpha_deg == worst.alpha_deg &&
          cell.beta_deg == worst.beta_deg)
        pg.svg.rect(x, y, cw, ch, "none", "class=\"worst\" stroke=\"#D55E00\" stroke-width=\"2.5\"");
    }
  // Cell centres at the grid values: the axes reach half a step beyond the first and last.
  auto axis = [](const std::vector<double>& v, double p0, double p1) {
    const double half = v.size() > 1 ? 0.5 * (v.back() - v.front()) / (v.size() - 1) : 1.0;
    return Axis{v.front() - half, v.back() + half, p0, p1};
  };
  const Axis x = axis(s.alphas, left, left + side), y = axis(s.betas, top + side, top);
  frame(pg.svg, x, y, nice_ticks(x.lo, x.hi, 6), nice_ticks(y.lo, y.hi, 6), "alpha, deg",
        "beta, deg");
  colour_bar(pg.svg, left + side + 30, top + 10, side - 20, cs, "px");
  pg.y = top + side + 45;
}

}  // namespace

std::string diff_report_json(const ModelDiff& d, const std::string& a_path,
                             const std::string& b_path, const std::string& tool_version) {
  const json::Tree root = json::new_object();
  cJSON* o = root.get();
  cJSON_AddStringToObject(o, "format", "carm-diff-report");
  cJSON_AddNumberToObject(o, "version", 1);
  cJSON_AddStringToObject(o, "tool", tool_version.c_str());
  cJSON_AddStringToObject(o, "a", a_path.c_str());
  cJSON_AddStringToObject(o, "b", b_path.c_str());
  cJSON_AddStringToObject(o, "a_kind", d.a_kind.c_str());
  cJSON_AddStringToObject(o, "b_kind", d.b_kind.c_str());
  cJSON_AddStringToObject(o, "metric", kMetric);
  cJSON* dom = cJSON_AddObjectToObject(o, "common_domain");
  num(dom, "alpha_min_deg", d.alpha_min_deg);
  num(dom, "alpha_max_deg", d.alpha_max_deg);
  num(dom, "beta_min_deg", d.beta_min_deg);
  num(dom, "beta_max_deg", d.beta_max_deg);
  num(dom, "sid_min_mm", d.sid_min_mm);
  num(dom, "sid_max_mm", d.sid_max_mm);
  cJSON_AddItemToObject(o, "isocentre_mm", json::exact_array(d.isocentre.data(), 3));
  cJSON* al = cJSON_AddObjectToObject(o, "alignment");
  cJSON_AddBoolToObject(al, "aligned", d.aligned);
  cJSON_AddStringToObject(al, "meaning", "A's world -> B's world: X_b = R X_a + t");
  const Eigen::Matrix<double, 3, 3, Eigen::RowMajor> R = d.a_to_b.R;
  cJSON_AddItemToObject(al, "R", json::exact_array(R.data(), 9));
  cJSON_AddItemToObject(al, "t_mm", json::exact_array(d.a_to_b.t.data(), 3));
  cJSON* s = cJSON_AddObjectToObject(o, "summary");
  num(s, "n_cells", static_cast<double>(d.n_cells));
  num(s, "mean_px", d.mean_px);
  num(s, "rms_px", d.rms_px);
  num(s, "max_px", d.max_px);
  num(s, "max_mm_at_isocentre", d.max_mm);
  cell_json(cJSON_AddObjectToObject(s, "worst"), d.worst);
  json::add_object_array(o, "sheets", d.sheets, [](cJSON* so, const DiffSheet& sh) {
    num(so, "sid_mm", sh.sid_mm);
    json::add_object_array(so, "cells", sh.cells, cell_json);
  });
  return json::print(o, "carm-diff: out of memory while printing the report");
}

std::string diff_report_svg(const ModelDiff& d, const std::string& a_path,
                            const std::string& b_path) {
  Page pg;
  pg.y += 10;
  const std::string title = "carm-diff " + a_path + " " + b_path;
  pg.svg.text(kMargin, pg.y, title, 18, "start", "font-weight=\"bold\" class=\"title\"");
  pg.y += 8;
  pg.say("largest difference " + sig(d.max_px) + " px (" + sig(d.max_mm) + " mm at the isocentre) at alpha " +
             label(d.worst.alpha_deg) + ", beta " + label(d.worst.beta_deg) + ", SID " +
             label(d.worst.sid_mm) + "; mean " + sig(d.mean_px) + " px over " +
             std::to_string(d.n_cells) + " read-outs",
         12, "font-weight=\"bold\" class=\"summary\"");
  pg.say(std::string(d.aligned ? "B's world aligned to A's by one rigid transform. "
                               : "No alignment: both models in one world frame. ") +
             "Pixel difference: " + kMetric + ".",
         10);
  std::vector<double> all;
  for (const DiffSheet& sh : d.sheets)
    for (const DiffCell& c : sh.cells)
      if (c.answered) all.push_back(c.max_px);
  const ColourScale cs = scale_for(all, false);
  for (const DiffSheet& sh : d.sheets) heat_map(pg, sh, cs, d.worst);
  return page_document(pg, title);
}

std::string diff_summary_text(const ModelDiff& d) {
  char line[320];
  std::snprintf(line, sizeof line,
                "common domain  alpha [%g, %g] deg, beta [%g, %g] deg, SID [%g, %g] mm\n"
                "largest        %.4f px (%.4f mm at the isocentre) at alpha %g, beta %g, SID %g\n"
                "mean           %.4f px over %zu read-outs (%s)\n",
                d.alpha_min_deg, d.alpha_max_deg, d.beta_min_deg, d.beta_max_deg, d.sid_min_mm,
                d.sid_max_mm, d.max_px, d.max_mm, d.worst.alpha_deg, d.worst.beta_deg,
                d.worst.sid_mm, d.mean_px, d.n_cells,
                d.aligned ? "B's world aligned to A's" : "no alignment");
  return line;
}

}  // namespace carm::fit
