#include "plot/flex_section.hpp"

#include "plot/flex_terms.hpp"

#include <algorithm>
#include <cmath>
#include <locale>
#include <sstream>

namespace carm::fit::plot {

namespace {

// Three significant digits in the shortest form (2.58e-05, 0.0123, 4.5): flex coefficients
// span many decades.
std::string g3(double v) {
  if (!std::isfinite(v)) return "n/a";
  std::ostringstream os;
  os.imbue(std::locale::classic());
  os.precision(3);
  os << v;
  return os.str();
}

// A channel's values as drawn: rotations in degrees, focal and aspect in parts per thousand.
struct Shown {
  double scale;
  const char* unit;
};
Shown shown(int channel) {
  if (channel <= kFlexRotZ) return {kRadToDeg, "deg"};
  if (channel == kFlexFocal || channel == kFlexAspect) return {1e3, "1e-3"};
  return {1.0, flex_channel_unit(channel)};
}

// The base is the rigid model the flex candidates are compared with: the row without flex
// coefficients (the first, as the fitter writes it).
int base_row(const std::vector<FlexCvRow>& rows) {
  for (std::size_t i = 0; i < rows.size(); ++i)
    if (rows[i].n_params == 0) return static_cast<int>(i);
  return -1;
}

void cv_chart(Page& pg, const FitResult& fit) {
  const std::vector<FlexCvRow>& rows = fit.flex_cv;
  const int n = static_cast<int>(rows.size());
  const int base = base_row(rows);
  double hi = 0;
  for (const FlexCvRow& r : rows)
    if (std::isfinite(r.heldout_mean_px)) hi = std::max(hi, r.heldout_mean_px);
  pg.say("(a) Held-out mean error of each candidate over whole left-out orientations (px): "
         "the rigid base (dashed line) and the flex bases with the channels they correct; "
         "a candidate is chosen only when it beats the base by a margin (docs/model.md, Flex).", 10);
  const double row_h = 16, top = pg.y + 14, h = std::max(2, n) * row_h;
  Axis x;
  x.lo = 0;
  x.hi = nice_ceil(hi > 0 ? hi * 1.05 : 1.0);
  x.p0 = kMargin + 170;
  x.p1 = kMargin + 520;
  Axis y;  // row i at the centre of its band, top to bottom
  y.lo = -0.5;
  y.hi = n - 0.5;
  y.p0 = top;
  y.p1 = top + h;
  Axis yframe = y;  // frame() draws y bottom to top; with no y ticks only the box matters
  yframe.p0 = top + h;
  yframe.p1 = top;
  frame(pg.svg, x, yframe, nice_ticks(x.lo, x.hi, 5), {}, "held-out mean (px)", "");
  std::string pts;
  for (int i = 0; i < n; ++i) {
    const FlexCvRow& r = rows[i];
    const double py = y.at(i);
    pg.svg.text(x.p0 - 8, py + 3.5, r.candidate + (i == base ? " (base)" : ""), 10, "end",
                "class=\"flex-cv-label\"");
    if (!std::isfinite(r.heldout_mean_px)) {
      pg.svg.text(x.p1 + 8, py + 3.5, "n/a", 10);
      continue;
    }
    const double px = x.at(r.heldout_mean_px);
    if (!pts.empty()) pts += ' ';
    pts += c(px) + "," + c(py);
    pg.svg.text(x.p1 + 8, py + 3.5,
                fixed(r.heldout_mean_px, 3) + " px, " + std::to_string(r.n_params) +
                    (r.n_params == 1 ? " free term" : " free terms") + (r.chosen ? ", chosen" : ""),
                10, "start", r.chosen ? "font-weight=\"bold\"" : "");
  }
  pg.svg.raw("<polyline class=\"flex-cv-curve\" fill=\"none\" stroke=\"" + std::string(kPalette[0]) +
             "\" stroke-width=\"1\" stroke-opacity=\"0.5\" points=\"" + pts + "\"/>\n");
  if (base >= 0 && std::isfinite(rows[base].heldout_mean_px)) {
    const double bx = x.at(rows[base].heldout_mean_px);
    pg.svg.line(bx, top, bx, top + h, "#555555", 1.2, "class=\"flex-cv-base\" stroke-dasharray=\"5 3\"");
  }
  for (int i = 0; i < n; ++i) {
    const FlexCvRow& r = rows[i];
    if (!std::isfinite(r.heldout_mean_px)) continue;
    const double px = x.at(r.heldout_mean_px), py = y.at(i);
    marker(pg.svg, i == base ? 1 : 0, px, py, i == base ? "#555555" : kPalette[0], 3, "flex-cv-point",
           r.candidate + ": held-out mean " + fixed(r.heldout_mean_px, 4) + " px, rms " +
               fixed(r.heldout_rms_px, 4) + " px, " + std::to_string(r.n_params) + " free terms");
    if (r.chosen)
      pg.svg.raw("<circle class=\"flex-cv-chosen\" cx=\"" + c(px) + "\" cy=\"" + c(py) +
                 "\" r=\"7\" fill=\"none\" stroke=\"#e8112d\" stroke-width=\"2\"/>\n");
  }
  pg.y = top + h + 36;
  int chosen = -1;
  for (int i = 0; i < n; ++i)
    if (rows[i].chosen) chosen = i;
  if (chosen < 0)
    pg.say("no candidate is marked chosen", 10);
  else if (chosen == base)
    pg.say("chosen: the rigid base " + rows[chosen].candidate + " (red circle): no flex candidate "
           "beat it by the margin, so model " + model_kind_name(fit.model.kind) + " was written.", 10);
  else
    pg.say("chosen: " + rows[chosen].candidate + " (red circle), " + fixed(rows[chosen].heldout_mean_px, 3) +
               " px held-out mean" +
               (base >= 0 ? " against the base's " + fixed(rows[base].heldout_mean_px, 3) + " px" : "") + ".",
           10);
}

// One small panel per channel with a non-zero coefficient: the channel over the calibrated
// alpha range at the lowest, middle and highest calibrated beta.
void term_panels(Page& pg, const FitResult& fit) {
  const FlexTerms& flex = fit.model.flex;
  const Domain& d = fit.model.domain;
  std::vector<int> channels;
  for (int ch = 0; ch < kFlexChannels; ++ch)
    for (double v : flex.coef[ch])
      if (v != 0.0) {
        channels.push_back(ch);
        break;
      }
  if (channels.empty()) {
    pg.omitted("no flex term is non-zero");
    return;
  }
  const double a0 = d.alpha_min_deg, a1 = std::max(d.alpha_max_deg, d.alpha_min_deg + 1e-6);
  std::vector<double> betas = {d.beta_min_deg};
  if (d.beta_max_deg > d.beta_min_deg) {
    betas.push_back(0.5 * (d.beta_min_deg + d.beta_max_deg));
    betas.push_back(d.beta_max_deg);
  }
  const std::string basis = std::string(flex_basis_name(flex.basis.kind)) + " basis, order " +
                            std::to_string(flex.basis.order);
  pg.say("(b) The fitted flex channels (" + basis + ") over the calibrated alpha range " + deg(a0) +
             ".." + deg(a1) + ", one curve per beta. rot: rotation of Eflex (deg), t: its "
             "translation (mm), focal: relative focal change, aspect: m - 1 (both x 1e-3), "
             "skew (px). No 1-sigma band: the terms of a channel are strongly correlated, so "
             "their separate sigmas do not give one; section 5 propagates the full covariance.",
         10);
  // The beta key.
  double kx = kMargin;
  pg.y += 16;
  for (std::size_t k = 0; k < betas.size(); ++k) {
    pg.svg.line(kx, pg.y - 4, kx + 20, pg.y - 4, kPalette[k], 1.6);
    pg.svg.text(kx + 25, pg.y, "beta " + deg(betas[k]), 10);
    kx += 110;
  }
  const int per_row = 3, n_alpha = 61;
  const double pw = 175, ph = 100, cell_w = kContentW / per_row, cell_h = ph + 58;
  const double top0 = pg.y + 18;
  for (std::size_t i = 0; i < channels.size(); ++i) {
    const int ch = channels[i];
    const Shown sh = shown(ch);
    const double left = kMargin + 52 + (i % per_row) * cell_w;
    const double top = top0 + (i / per_row) * cell_h;
    std::vector<std::vector<double>> curves(betas.size());
    double lo = HUGE_VAL, hi = -HUGE_VAL;
    for (std::size_t k = 0; k < betas.size(); ++k)
      for (int s = 0; s < n_alpha; ++s) {
        const double a = a0 + (a1 - a0) * s / (n_alpha - 1);
        const double v = sh.scale * flex_channel_value(flex, ch, a, betas[k]);
        curves[k].push_back(v);
        if (std::isfinite(v)) lo = std::min(lo, v), hi = std::max(hi, v);
      }
    if (!(hi >= lo)) lo = -1, hi = 1;
    if (hi - lo < 1e-12 * std::max(1.0, std::fabs(hi))) {  // a constant: give it some room
      const double pad = std::max(1e-9, 0.1 * std::fabs(hi));
      lo -= pad, hi += pad;
    }
    const std::vector<double> yt = nice_ticks(lo, hi, 3);
    Axis x, y;
    x.lo = a0, x.hi = a1, x.p0 = left, x.p1 = left + pw;
    y.lo = lo, y.hi = hi, y.p0 = top + ph, y.p1 = top;
    pg.svg.raw("<g class=\"flex-panel\"><title>" + xml_escape(std::string("flex.") + flex_channel_name(ch)) +
               "</title>\n");
    frame(pg.svg, x, y, nice_ticks(a0, a1, 4), yt, "alpha (deg)", sh.unit);
    pg.svg.text(left, top - 6, std::string(flex_channel_name(ch)), 11, "start", "font-weight=\"bold\"");
    for (std::size_t k = 0; k < betas.size(); ++k) {
      std::string pts;
      for (int s = 0; s < n_alpha; ++s) {
        if (!std::isfinite(curves[k][s])) continue;
        if (!pts.empty()) pts += ' ';
        pts += c(x.at(a0 + (a1 - a0) * s / (n_alpha - 1))) + "," + c(y.at(curves[k][s]));
      }
      pg.svg.raw("<polyline class=\"flex-curve\" fill=\"none\" stroke=\"" + std::string(kPalette[k]) +
                 "\" stroke-width=\"1.4\" points=\"" + pts + "\"/>\n");
    }
    pg.svg.raw("</g>\n");
  }
  pg.y = top0 + ((channels.size() + per_row - 1) / per_row) * cell_h - 10;
}

// The free terms, three columns: name, value, sigma, in the coefficients' own units.
void term_table(Page& pg, const std::vector<FlexTermRow>& rows) {
  std::vector<const FlexTermRow*> free;
  int held = 0, unknown = 0;
  for (const FlexTermRow& r : rows) {
    if (r.in_table && r.held) {
      ++held;
      continue;
    }
    if (!r.in_table) {
      ++unknown;
      if (r.value == 0.0) continue;  // most likely held at 0; nothing to show
    }
    free.push_back(&r);
  }
  pg.say("(c) The free flex coefficients: value \u00b1 1 sigma in the coefficient's unit (rot: rad, "
         "t: mm, focal and aspect: 1, skew: px). " + std::to_string(held) +
             " term(s) held (the parameter table in the report JSON says why).", 10);
  if (unknown)
    pg.say(std::to_string(unknown) + " term(s) have no row in the parameter table: no sigma and no "
           "hold known; those at exactly 0 are left out here.", 10, "class=\"flex-untabled\"");
  const int cols = 3;
  const double col_w = kContentW / cols, row_h = 14;
  const int per_col = static_cast<int>((free.size() + cols - 1) / cols);
  const double top = pg.y + 16;
  for (std::size_t i = 0; i < free.size(); ++i) {
    const FlexTermRow& r = *free[i];
    const double x = kMargin + (i / std::max(1, per_col)) * col_w;
    const double y = top + (i % std::max(1, per_col)) * row_h;
    const std::string sigma = r.in_table ? g3(r.sigma) : "n/a";
    pg.svg.raw("<g class=\"flex-term\"><title>" + xml_escape(r.name + " = " + g3(r.value) + " \u00b1 " + sigma + " " +
                                                               flex_channel_unit(r.channel)) +
               "</title>\n");
    pg.svg.text(x, y, r.name.substr(5), 9.5);  // without the "flex." prefix
    pg.svg.text(x + 118, y, g3(r.value) + " \u00b1 " + sigma, 9.5);
    pg.svg.raw("</g>\n");
  }
  pg.y = top + per_col * row_h;
}

}  // namespace

void flex_section(Page& pg, const FitResult& fit) {
  if (fit.flex_cv.empty()) return;  // a rigid fit that did not try flex: no section at all
  pg.heading("6. Flex: the gantry's bending (cross-validation and fitted terms)");
  cv_chart(pg, fit);
  if (fit.model.kind != ModelKind::Flex) {
    pg.omitted(std::string("no flex terms: model ") + model_kind_name(fit.model.kind) +
               " was kept, so the written model has none");
    return;
  }
  const std::vector<FlexTermRow> rows = flex_term_rows(fit);
  term_panels(pg, fit);
  term_table(pg, rows);
}

}  // namespace carm::fit::plot
