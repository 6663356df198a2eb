#include "plot/fit_report_svg.hpp"
#include "plot/flex_section.hpp"
#include "plot/svg_page.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <locale>
#include <map>
#include <sstream>

namespace carm::fit {
namespace plot {

std::string xml_escape(const std::string& text) {
  std::string out;
  out.reserve(text.size());
  const auto* s = reinterpret_cast<const unsigned char*>(text.data());
  const std::size_t n = text.size();
  for (std::size_t i = 0; i < n;) {
    const unsigned char c = s[i];
    if (c < 0x80) {
      switch (c) {
        case '&': out += "&amp;"; break;
        case '<': out += "&lt;"; break;
        case '>': out += "&gt;"; break;
        case '"': out += "&quot;"; break;
        case '\'': out += "&apos;"; break;
        default:
          // XML 1.0 allows only tab, newline and carriage return below 0x20.
          out += (c < 0x20 && c != '\t' && c != '\n' && c != '\r') || c == 0x7f
                     ? '?'
                     : static_cast<char>(c);
      }
      ++i;
      continue;
    }
    // A well-formed UTF-8 sequence is copied; anything else becomes '?'.
    int len = 0;
    std::uint32_t cp = 0;
    if (c >= 0xc2 && c <= 0xdf) len = 2, cp = c & 0x1f;
    else if (c >= 0xe0 && c <= 0xef) len = 3, cp = c & 0x0f;
    else if (c >= 0xf0 && c <= 0xf4) len = 4, cp = c & 0x07;
    bool ok = len > 0 && i + len <= n;
    for (int k = 1; ok && k < len; ++k) {
      if ((s[i + k] & 0xc0) != 0x80) ok = false;
      else cp = (cp << 6) | (s[i + k] & 0x3f);
    }
    // Overlong forms, surrogates, beyond U+10FFFF and the non-characters U+FFFE/U+FFFF.
    if (ok && ((len == 3 && cp < 0x800) || (len == 4 && (cp < 0x10000 || cp > 0x10ffff)) ||
               (cp >= 0xd800 && cp <= 0xdfff) || cp == 0xfffe || cp == 0xffff))
      ok = false;
    if (ok) {
      out.append(text, i, static_cast<std::size_t>(len));
      i += static_cast<std::size_t>(len);
    } else {
      out += '?';
      ++i;
    }
  }
  return out;
}

namespace {
double nice_step(double raw) {
  const double p = std::pow(10.0, std::floor(std::log10(raw)));
  const double m = raw / p;
  const double e = 1e-9;  // 0.02 / 0.01 is 2.0000000000000004
  return (m <= 1.0 + e ? 1.0 : m <= 2.0 + e ? 2.0 : m <= 5.0 + e ? 5.0 : 10.0) * p;
}
}  // namespace

std::vector<double> nice_ticks(double lo, double hi, int target) {
  std::vector<double> t;
  if (!std::isfinite(lo) || !std::isfinite(hi)) return t;
  if (hi < lo) std::swap(lo, hi);
  if (hi == lo) return {lo};
  double step = nice_step((hi - lo) / std::max(1, target));
  // Too few ticks inside the range: halve the step until there are at least two.
  for (int guard = 0; guard < 4; ++guard) {
    const double first = std::ceil(lo / step - 1e-9) * step;
    if (first + step <= hi + 1e-9 * step) break;
    step /= (guard % 2 == 0) ? 2.0 : 2.5;
  }
  const double first = std::ceil(lo / step - 1e-9);
  for (double k = first;; k += 1.0) {
    double v = k * step;
    if (v > hi + 1e-9 * step) break;
    if (std::fabs(v) < 1e-12 * step) v = 0.0;
    t.push_back(v);
    if (t.size() > 1000) break;
  }
  return t;
}

double nice_ceil(double x) {
  if (!(x > 0) || !std::isfinite(x)) return 1.0;
  const double p = std::pow(10.0, std::floor(std::log10(x)));
  for (double m : {1.0, 2.0, 2.5, 5.0, 10.0})
    if (m * p >= x * (1 - 1e-12)) return m * p;
  return 10.0 * p;
}

}  // namespace plot

namespace {

using namespace plot;  // the page primitives of plot/svg_page.hpp

// ---- 1. residuals over the orientation grid (Table 1) ----

struct Cell {
  int n_views = 0, n_points = 0, n_rejected = 0, used = 0;
  double mean_sum = 0, max_px = 0;
  std::string tip;
};

void residual_grid(Page& pg, const FitResult& fit) {
  pg.heading("1. Residual per view over the orientation grid (paper Table 1)");
  if (fit.views.empty()) {
    pg.omitted("no per-view residuals: the fit result has no views");
    return;
  }
  pg.say("Colour: mean residual of the view's inlier points (px). Number: max residual (px). "
         "Rows alpha, columns beta. Blank: no calibrated view there.", 10);

  // One grid per SID (the paper's three data sets); one colour scale for all.
  std::map<long long, std::vector<const ViewReport*>> by_sid;
  std::vector<double> means;
  for (const ViewReport& v : fit.views) {
    by_sid[sid_key(v.sid_mm)].push_back(&v);
    means.push_back(v.mean_px);
  }
  // Linear: residuals are compared with the paper's 0.5 px and 2 px marks.
  const ColourScale cs = scale_for(means, false);
  int views_rejected = 0, points_rejected = 0;
  bool repeated = false;

  for (const auto& [sk, views] : by_sid) {
    std::map<long long, double> alphas, betas;
    for (const ViewReport* v : views) {
      alphas.emplace(angle_key(v->alpha_deg), v->alpha_deg);
      betas.emplace(angle_key(v->beta_deg), v->beta_deg);
    }
    std::map<std::pair<long long, long long>, Cell> cells;
    for (const ViewReport* v : views) {
      Cell& cl = cells[{angle_key(v->alpha_deg), angle_key(v->beta_deg)}];
      const int used = v->n_points - v->n_rejected;
      ++cl.n_views;
      cl.n_points += v->n_points;
      cl.n_rejected += v->n_rejected;
      // Views that fall in one cell (repeated shots): point-weighted mean, largest max.
      cl.mean_sum += v->mean_px * std::max(used, 1);
      cl.used += std::max(used, 1);
      if (std::isfinite(v->max_px)) cl.max_px = std::max(cl.max_px, v->max_px);
      else cl.max_px = v->max_px;
      if (!cl.tip.empty()) cl.tip += "; ";
      cl.tip += "view " + std::to_string(v->dataset_index) + ": alpha " + deg(v->alpha_deg) +
                " beta " + deg(v->beta_deg) + " sid " + label(v->sid_mm) + " mm, mean " +
                fixed(v->mean_px, 3) + " px, max " + fixed(v->max_px, 3) + " px, " +
                std::to_string(v->n_points) + " points, " + std::to_string(v->n_rejected) +
                " rejected";
      if (v->n_rejected > 0) {
        ++views_rejected;
        points_rejected += v->n_rejected;
      }
    }
    const int nr = static_cast<int>(alphas.size()), nc = static_cast<int>(betas.size());
    const double label_w = 56, bar_w = 70;
    // Orientations off a regular grid give many columns: the cells shrink to fit the page
    // and, below 22 units, carry no number (the tooltip still has it) and sparser labels.
    const double cw = std::min(64.0, std::max(4.0, (kContentW - label_w - bar_w) / nc));
    const double ch = std::min(30.0, std::max(16.0, cw * 0.55));
    const double fs = std::min(11.0, std::max(6.5, cw / 4.6));
    const bool numbers = cw >= 22;
    const int col_every = static_cast<int>(std::ceil(24.0 / cw)), row_every = static_cast<int>(std::ceil(12.0 / ch));

    pg.y += 20;
    const double sid_mm = views.front()->sid_mm;
    pg.svg.text(kMargin, pg.y, "SID " + label(std::round(sid_mm * 10) / 10) + " mm: " +
                                   std::to_string(views.size()) + " views", 11, "start",
                "font-weight=\"bold\"");
    pg.y += 8;
    const double gx = kMargin + label_w, gy = pg.y + 30;
    pg.svg.text(gx + nc * cw / 2, pg.y + 10, "beta (deg)", 10, "middle");
    int j = 0;
    for (const auto& [bk, b] : betas) {
      if (j % col_every == 0)
        pg.svg.text(gx + (j + 0.5) * cw, gy - 4, label(std::round(b * 100) / 100), fs, "middle");
      ++j;
    }
    int i = 0;
    for (const auto& [ak, a] : alphas) {
      const double cy = gy + i * ch;
      if (i % row_every == 0)
        pg.svg.text(gx - 6, cy + ch / 2 + fs * 0.35, label(std::round(a * 100) / 100), fs, "end");
      int jj = 0;
      for (const auto& [bk, b] : betas) {
        const double cx = gx + jj * cw;
        ++jj;
        auto it = cells.find({ak, bk});
        if (it == cells.end()) {
          pg.svg.rect(cx, cy, cw, ch, "none", "stroke=\"#dddddd\" stroke-width=\"0.5\"");
          continue;
        }
        const Cell& cl = it->second;
        const double mean = cl.mean_sum / cl.used;
        const Rgb col = viridis(cs.t(mean));
        pg.svg.raw("<g class=\"cell\"><title>" + xml_escape(cl.tip) + "</title>\n");
        pg.svg.rect(cx, cy, cw, ch, std::isfinite(mean) ? hex(col) : "#cccccc",
                    "stroke=\"#ffffff\" stroke-width=\"0.8\"");
        if (numbers)
          pg.svg.text(cx + cw / 2, cy + ch / 2 + fs * 0.35, fixed(cl.max_px, 2), fs, "middle",
                      std::string("class=\"max\" fill=\"") +
                          (dark(col) && std::isfinite(mean) ? "#ffffff" : "#000000") + "\"");
        if (cl.n_rejected > 0) {
          const double m = std::min(cw, ch) * 0.38;
          pg.svg.raw("<polygon class=\"rejected\" fill=\"#e8112d\" stroke=\"#ffffff\" stroke-width=\"0.6\" points=\"" +
                     c(cx + cw - m) + "," + c(cy) + " " + c(cx + cw) + "," + c(cy) + " " +
                     c(cx + cw) + "," + c(cy + m) + "\"/>\n");
        }
        repeated = repeated || cl.n_views > 1;
        if (cl.n_views > 1 && numbers)
          pg.svg.text(cx + 2, cy + fs * 0.8, "x" + std::to_string(cl.n_views), fs * 0.7, "start",
                      std::string("fill=\"") + (dark(col) ? "#ffffff" : "#000000") + "\"");
        pg.svg.raw("</g>\n");
      }
      ++i;
    }
    pg.svg.text(gx - label_w + 4, gy + nr * ch / 2, "alpha (deg)", 10, "middle",
                "transform=\"rotate(-90 " + c(gx - label_w + 4) + " " + c(gy + nr * ch / 2) + ")\"");
    const double bar_h = std::max(100.0, nr * ch);
    colour_bar(pg.svg, gx + nc * cw + 16, gy, bar_h, cs, "mean px");
    pg.y = gy + std::max(nr * ch, bar_h) + 4;
    if (!numbers) {
      pg.say("Too many distinct angles for numbers in the cells (" + std::to_string(nr) + " x " +
                 std::to_string(nc) + "): the max of each view is in its tooltip and in the JSON.",
             10);
    }
  }
  // The key to the marks.
  pg.y += 16;
  if (views_rejected == 0) {
    pg.svg.text(kMargin, pg.y, "No view has rejected points.", 10);
  } else {
    pg.svg.raw("<polygon fill=\"#e8112d\" points=\"" + c(kMargin) + "," + c(pg.y - 10) + " " +
               c(kMargin + 10) + "," + c(pg.y - 10) + " " + c(kMargin + 10) + "," + c(pg.y) + "\"/>\n");
    pg.svg.text(kMargin + 16, pg.y,
                "red corner: the view has rejected points (" + std::to_string(views_rejected) +
                    (views_rejected == 1 ? " view, " : " views, ") + std::to_string(points_rejected) +
                    (points_rejected == 1 ? " point" : " points") + " rejected in all).",
                10);
  }
  if (repeated)
    pg.say("\"x2\" in a cell: two views at that orientation (mean pooled, max of both).", 10);
  pg.y += 2;
}

// ---- 2. the LM log (Fig. 8) ----

void iteration_log(Page& pg, const FitResult& fit) {
  pg.heading("2. Levenberg-Marquardt iterations (paper Fig. 8)");
  // A run is one solve: consecutive rows of one stage with rising iteration numbers. A
  // stage may hold many runs (the per-view fits solve each view on its own).
  std::vector<std::string> stages;
  std::map<std::string, std::vector<std::vector<const IterationLog*>>> by_stage;
  double lo = HUGE_VAL, hi = 0;
  int it_max = 1;
  const IterationLog* prev = nullptr;
  for (const IterationLog& it : fit.log) {
    if (!by_stage.count(it.stage)) stages.push_back(it.stage);
    auto& runs = by_stage[it.stage];
    if (!prev || prev->stage != it.stage || it.iteration <= prev->iteration) runs.emplace_back();
    runs.back().push_back(&it);
    prev = &it;
    if (std::isfinite(it.rms_px) && it.rms_px > 0) {
      lo = std::min(lo, it.rms_px);
      hi = std::max(hi, it.rms_px);
    }
    it_max = std::max(it_max, it.iteration);
  }
  if (fit.log.empty() || hi <= 0) {
    pg.omitted(fit.log.empty()
                   ? std::string("no iteration log: model ") + model_kind_name(fit.model.kind) +
                         " recorded no Levenberg-Marquardt iterations"
                   : "no iteration log: no iteration has a positive finite rms");
    return;
  }
  pg.say("rms reprojection error after each accepted step, one curve per solve, one colour per "
         "stage (\".stageN\": parameters freed in steps; \".refitN\": after rejecting outliers; "
         "per-view: one solve per view).", 10);
  Axis y;
  y.log = true;
  log_bounds(lo, hi, &y.lo, &y.hi);
  const double top = pg.y + 14, h = 220;
  y.p0 = top + h;
  y.p1 = top;
  Axis x;
  x.lo = 0;
  x.hi = std::max(2.0, std::ceil(it_max * 1.05));
  x.p0 = kMargin + 50;
  x.p1 = kMargin + 540;
  std::vector<double> xt;
  for (double v : nice_ticks(x.lo, x.hi, 8))
    if (std::fabs(v - std::round(v)) < 1e-9) xt.push_back(v);
  frame(pg.svg, x, y, xt, log_axis_ticks(y.lo, y.hi), "iteration", "rms (px, log scale)");
  double ly = top + 8;
  const double lx = x.p1 + 18;
  pg.svg.text(lx, ly, "stage (iterations, final rms)", 10, "start", "font-weight=\"bold\"");
  ly += 6;
  int clipped = 0;
  // Bundles of many small solves first, so that the main stages stay on top.
  for (int pass = 0; pass < 2; ++pass)
    for (int k = 0; k < static_cast<int>(stages.size()); ++k) {
      const std::string& st = stages[k];
      const std::vector<std::vector<const IterationLog*>>& runs = by_stage[st];
      const bool bundle = runs.size() > 3;  // thin lines, small marks
      if (bundle != (pass == 0)) continue;
      const std::string col = kPalette[k % kPaletteN];
      const std::string dash = kDashes[(k / kPaletteN) % 3];
      pg.svg.raw("<g class=\"stage\"><title>" + xml_escape(st) + "</title>\n");
      for (const std::vector<const IterationLog*>& rows : runs) {
        std::string pts;
        for (const IterationLog* r : rows) {
          if (!std::isfinite(r->rms_px)) continue;
          if (r->rms_px <= 0) ++clipped;
          if (!pts.empty()) pts += ' ';
          pts += c(x.at(r->iteration)) + "," + c(y.at(r->rms_px));
        }
        pg.svg.raw("<polyline class=\"lm-curve\" fill=\"none\" stroke=\"" + col + "\" stroke-width=\"" +
                   (bundle ? "0.7\" stroke-opacity=\"0.6\"" : "1.6\"") +
                   (dash[0] ? std::string(" stroke-dasharray=\"") + dash + "\"" : "") + " points=\"" + pts +
                   "\"/>\n");
        for (const IterationLog* r : rows)
          if (std::isfinite(r->rms_px))
            marker(pg.svg, k, x.at(r->iteration), y.at(r->rms_px), col, bundle ? 1.4 : 2.6, "lm-point",
                   st + " iteration " + std::to_string(r->iteration) + ": rms " + fixed(r->rms_px, 4) +
                       " px, lambda " + fixed(r->lambda, 6));
      }
      pg.svg.raw("</g>\n");
    }
  for (int k = 0; k < static_cast<int>(stages.size()); ++k) {
    const std::string& st = stages[k];
    const std::vector<std::vector<const IterationLog*>>& runs = by_stage[st];
    const std::string col = kPalette[k % kPaletteN];
    const std::string dash = kDashes[(k / kPaletteN) % 3];
    std::size_t n_it = 0;
    for (const auto& rows : runs) n_it += rows.size();
    if (ly + 14 < top + h + 30) {
      ly += 14;
      pg.svg.line(lx, ly - 4, lx + 18, ly - 4, col, 1.6,
                  dash[0] ? std::string("stroke-dasharray=\"") + dash + "\"" : "");
      marker(pg.svg, k, lx + 9, ly - 4, col, 2.6, "legend", "");
      const std::string what = runs.size() > 1
                                   ? std::to_string(runs.size()) + " solves, " + std::to_string(n_it) + " it."
                                   : std::to_string(n_it) + ", " + fixed(runs.back().back()->rms_px, 3);
      pg.svg.text(lx + 24, ly, st + " (" + what + ")", 10);
    } else {
      pg.svg.text(lx, ly + 14, "... and " + std::to_string(stages.size() - k) + " more stages", 10);
      break;
    }
  }
  pg.y = top + h + 36;
  if (clipped)
    pg.say(std::to_string(clipped) + " iteration(s) with rms 0 drawn at the bottom of the axis.", 10);
}

// ---- 3. the axis check (Fig. 9) ----

struct Stat {
  int n = 0;
  double mean = 0, sd = 0;
};
Stat stat(const std::vector<double>& v) {
  Stat s;
  double sum = 0, sum2 = 0;
  for (double x : v)
    if (std::isfinite(x)) {
      ++s.n;
      sum += x;
      sum2 += x * x;
    }
  if (s.n) {
    s.mean = sum / s.n;
    s.sd = s.n > 1 ? std::sqrt(std::max(0.0, (sum2 - s.n * s.mean * s.mean) / (s.n - 1))) : 0;
  }
  return s;
}

void dot_panel(Svg& s, double left, double top, double w, double h, int n,
               const std::vector<double>& a, const std::vector<double>& b,
               const std::vector<std::string>& tips_a, const std::vector<std::string>& tips_b,
               const std::string& ylabel, const std::string& cls) {
  double mx = 0;
  for (const std::vector<double>* v : {&a, &b})
    for (double x : *v)
      if (std::isfinite(x) && x >= 0) mx = std::max(mx, x);
  Axis x;
  x.lo = 0;
  x.hi = n + 1;
  x.p0 = left;
  x.p1 = left + w;
  Axis y;
  y.lo = 0;
  y.hi = plot::nice_ceil(mx > 0 ? mx * 1.05 : 1e-3);
  y.p0 = top + h;
  y.p1 = top;
  std::vector<double> xt;
  for (double v : nice_ticks(1, n, 6))
    if (std::fabs(v - std::round(v)) < 1e-9) xt.push_back(v);
  frame(s, x, y, xt, nice_ticks(y.lo, y.hi, 5), "view number (fit order)", ylabel);
  for (int i = 0; i < n; ++i) {
    if (i < static_cast<int>(a.size()) && std::isfinite(a[i]) && a[i] >= 0)
      marker(s, 0, x.at(i + 1 - 0.12), y.at(a[i]), kPalette[0], 2.4, cls + "-alpha", tips_a[i]);
    if (i < static_cast<int>(b.size()) && std::isfinite(b[i]) && b[i] >= 0)
      marker(s, 1, x.at(i + 1 + 0.12), y.at(b[i]), kPalette[1], 2.2, cls + "-beta", tips_b[i]);
  }
}

void axis_check(Page& pg, const FitResult& fit) {
  pg.heading("3. Axis check: each view's own rotation against the model (paper Fig. 9)");
  if (fit.axis_check.empty()) {
    pg.omitted(fit.model.kind == ModelKind::PerView
                   ? "no axis check: model per-view has no rotation axes"
                   : std::string("no axis check: the fit result of model ") +
                         model_kind_name(fit.model.kind) + " has no axis-check rows");
    return;
  }
  const int n = static_cast<int>(fit.axis_check.size());
  std::vector<double> aa, ba, ax, bx;
  std::vector<std::string> ta, tb, txa, txb;
  int a_zero = 0, b_zero = 0;
  for (const AxisCheckRow& r : fit.axis_check) {
    const std::string who = "view " + std::to_string(r.dataset_index) + " (alpha " +
                            deg(r.alpha_deg) + ", beta " + deg(r.beta_deg) + ")";
    aa.push_back(r.alpha_angle_err_deg);
    ba.push_back(r.beta_angle_err_deg);
    ta.push_back(who + ": alpha angle error " + fixed(r.alpha_angle_err_deg, 4) + " deg");
    tb.push_back(who + ": beta angle error " + fixed(r.beta_angle_err_deg, 4) + " deg");
    // A negative axis error means the angle was 0: the view has no axis direction.
    ax.push_back(r.alpha_axis_err_deg >= 0 ? r.alpha_axis_err_deg : NAN);
    bx.push_back(r.beta_axis_err_deg >= 0 ? r.beta_axis_err_deg : NAN);
    a_zero += !(r.alpha_axis_err_deg >= 0);
    b_zero += !(r.beta_axis_err_deg >= 0);
    txa.push_back(who + ": alpha axis error " + fixed(r.alpha_axis_err_deg, 4) + " deg");
    txb.push_back(who + ": beta axis error " + fixed(r.beta_axis_err_deg, 4) + " deg");
  }
  pg.say("(a) |recovered rotation angle - console angle|; (b) angle between the recovered and "
         "the fitted axis. Blue circles: alpha; orange squares: beta.", 10);
  const double top = pg.y + 22, h = 180, w = 290;
  pg.svg.text(kMargin + 50, top - 6, "(a) rotation-angle error", 11, "start", "font-weight=\"bold\"");
  pg.svg.text(kMargin + 50 + w + 90, top - 6, "(b) axis-direction error", 11, "start",
              "font-weight=\"bold\"");
  dot_panel(pg.svg, kMargin + 50, top, w, h, n, aa, ba, ta, tb, "angle error (deg)", "angle");
  dot_panel(pg.svg, kMargin + 50 + w + 90, top, w, h, n, ax, bx, txa, txb, "axis error (deg)",
            "axis");
  pg.y = top + h + 36;
  const Stat sa = stat(aa), sb = stat(ba), sxa = stat(ax), sxb = stat(bx);
  auto ms = [](const Stat& s) {
    return s.n ? sig(s.mean) + " \u00b1 " + sig(s.sd) + " deg (" + std::to_string(s.n) + " views)"
               : std::string("none");
  };
  pg.say("angle error, mean \u00b1 sd: alpha " + ms(sa) + ", beta " + ms(sb), 10);
  pg.say("axis error, mean \u00b1 sd: alpha " + ms(sxa) + ", beta " + ms(sxb), 10);
  pg.say("(b) leaves out the views whose angle is 0 (no axis direction): " + std::to_string(a_zero) +
             " with alpha = 0, " + std::to_string(b_zero) + " with beta = 0.",
         10, "class=\"axis-omitted\"");
}

// ---- 4. cross-validation ----

bool has_poly(ModelKind k) { return k == ModelKind::M2 || k == ModelKind::M3; }

void cross_validation(Page& pg, const FitResult& fit) {
  pg.heading("4. Cross-validation of the principal-point polynomial degrees");
  const char* kn = model_kind_name(fit.model.kind);
  if (fit.cv.empty()) {
    if (has_poly(fit.model.kind))
      pg.omitted(std::string("no cross-validation: model ") + kn + " used degrees (" +
                 std::to_string(fit.model.u0_poly.degree) + ", " +
                 std::to_string(fit.model.v0_poly.degree) +
                 ") as given, or had too few orientations to cross-validate");
    else
      pg.omitted(std::string("no cross-validation: model ") + kn);
    return;
  }
  pg.say("Held-out mean error of the principal point over whole left-out orientations (px), "
         "per u0 degree, one curve per v0 degree.", 10);
  std::map<int, std::vector<const CvRow*>> by_v;
  double lo = HUGE_VAL, hi = 0;
  int du_max = 0, du_min = 1 << 30;
  for (const CvRow& r : fit.cv) {
    by_v[r.deg_v].push_back(&r);
    if (std::isfinite(r.heldout_mean_px) && r.heldout_mean_px > 0) {
      lo = std::min(lo, r.heldout_mean_px);
      hi = std::max(hi, r.heldout_mean_px);
    }
    du_max = std::max(du_max, r.deg_u);
    du_min = std::min(du_min, r.deg_u);
  }
  for (auto& [dv, rows] : by_v)
    std::stable_sort(rows.begin(), rows.end(),
                     [](const CvRow* a, const CvRow* b) { return a->deg_u < b->deg_u; });
  const double top = pg.y + 14, h = 170;
  Axis y;
  if (hi <= 0) lo = 0.1, hi = 1;
  y.log = hi / lo > 20;
  if (y.log) {
    log_bounds(lo, hi, &y.lo, &y.hi);
  } else {
    y.lo = 0;
    y.hi = plot::nice_ceil(hi * 1.05);
  }
  y.p0 = top + h;
  y.p1 = top;
  Axis x;
  x.lo = du_min - 0.3;
  x.hi = du_max + 0.3;
  x.p0 = kMargin + 50;
  x.p1 = kMargin + 390;
  std::vector<double> xt;
  for (int d = du_min; d <= du_max; ++d) xt.push_back(d);
  frame(pg.svg, x, y, xt, y.log ? log_axis_ticks(y.lo, y.hi) : nice_ticks(y.lo, y.hi, 5),
        "u0 degree", std::string("held-out mean (px") + (y.log ? ", log)" : ")"));
  const bool chosen_known = has_poly(fit.model.kind);
  const int cu = fit.model.u0_poly.degree, cvd = fit.model.v0_poly.degree;
  const CvRow* chosen = nullptr;
  int k = 0;
  double ly = top + 8;
  const double lx = x.p1 + 18;
  for (const auto& [dv, rows] : by_v) {
    const std::string col = kPalette[k % kPaletteN];
    std::string pts;
    for (const CvRow* r : rows) {
      if (!std::isfinite(r->heldout_mean_px)) continue;
      if (!pts.empty()) pts += ' ';
      pts += c(x.at(r->deg_u)) + "," + c(y.at(r->heldout_mean_px));
    }
    pg.svg.raw("<polyline class=\"cv-curve\" fill=\"none\" stroke=\"" + col +
               "\" stroke-width=\"1.4\" points=\"" + pts + "\"/>\n");
    for (const CvRow* r : rows) {
      if (!std::isfinite(r->heldout_mean_px)) continue;
      marker(pg.svg, k, x.at(r->deg_u), y.at(r->heldout_mean_px), col, 2.6, "cv-point",
             "degrees (" + std::to_string(r->deg_u) + ", " + std::to_string(r->deg_v) +
                 "): held-out mean " + fixed(r->heldout_mean_px, 3) + " px, rms " +
                 fixed(r->heldout_rms_px, 3) + " px");
      if (chosen_known && r->deg_u == cu && r->deg_v == cvd) chosen = r;
    }
    if (ly + 14 < top + h) {
      ly += 14;
      pg.svg.line(lx, ly - 4, lx + 18, ly - 4, col, 1.4);
      marker(pg.svg, k, lx + 9, ly - 4, col, 2.6, "legend", "");
      pg.svg.text(lx + 24, ly, "v0 degree " + std::to_string(dv), 10);
    }
    ++k;
  }
  if (chosen && std::isfinite(chosen->heldout_mean_px)) {
    const double px = x.at(chosen->deg_u), py = y.at(chosen->heldout_mean_px);
    pg.svg.raw("<circle class=\"cv-chosen\" cx=\"" + c(px) + "\" cy=\"" + c(py) +
               "\" r=\"7\" fill=\"none\" stroke=\"#e8112d\" stroke-width=\"2\"/>\n");
    ly += 18;
    pg.svg.raw("<circle cx=\"" + c(lx + 9) + "\" cy=\"" + c(ly - 4) +
               "\" r=\"6\" fill=\"none\" stroke=\"#e8112d\" stroke-width=\"2\"/>\n");
    pg.svg.text(lx + 24, ly, "chosen: (" + std::to_string(cu) + ", " + std::to_string(cvd) +
                                 "), " + fixed(chosen->heldout_mean_px, 3) + " px",
                10);
  }
  pg.y = top + h + 36;
  if (!chosen)
    pg.say(chosen_known ? "the chosen degrees (" + std::to_string(cu) + ", " + std::to_string(cvd) +
                              ") are not among the rows tried"
                        : std::string("model ") + kn + " has no principal-point polynomial: no degree chosen",
           10);
}

// ---- 5. projection uncertainty ----

void uncertainty(Page& pg, const FitResult& fit) {
  pg.heading("5. Projection uncertainty over (alpha, beta), 1 sigma");
  std::vector<const UncertaintyRow*> rows;
  for (const UncertaintyRow& u : fit.uncertainty)
    if (std::isfinite(u.alpha_deg) && std::isfinite(u.beta_deg)) rows.push_back(&u);
  if (rows.empty()) {
    pg.omitted(fit.model.kind == ModelKind::PerView
                   ? "no projection uncertainty: model per-view has no motion model to query"
                   : "no projection uncertainty: the parameter covariance was not available (see notes)");
    return;
  }
  pg.say("rms over a lattice of points around the isocentre of the image-point standard "
         "deviation, from the parameter covariance (px). Cells: the sampled orientations (not to scale).", 10);
  std::map<long long, std::vector<const UncertaintyRow*>> by_sid;
  std::vector<double> vals;
  for (const UncertaintyRow* u : rows) {
    by_sid[sid_key(u->sid_mm)].push_back(u);
    vals.push_back(u->rms_px);
  }
  const ColourScale cs = scale_for(vals, true);
  for (const auto& [sk, us] : by_sid) {
    std::map<long long, double> am, bm;
    for (const UncertaintyRow* u : us) {
      am.emplace(angle_key(u->alpha_deg), u->alpha_deg);
      bm.emplace(angle_key(u->beta_deg), u->beta_deg);
    }
    std::vector<double> av, bv;
    for (const auto& kv : am) av.push_back(kv.second);
    for (const auto& kv : bm) bv.push_back(kv.second);
    pg.y += 20;
    pg.svg.text(kMargin, pg.y, "SID " + label(std::round(us.front()->sid_mm * 10) / 10) + " mm", 11,
                "start", "font-weight=\"bold\"");
    // One cell per sampled orientation, alpha down the rows as in section 1.
    const int na = static_cast<int>(av.size()), nb = static_cast<int>(bv.size());
    const double label_w = 56;
    const double cw = std::min(72.0, std::max(22.0, 460.0 / nb)), ch = 28;
    const double fs = std::min(10.5, std::max(6.5, cw / 4.8));
    const double gx = kMargin + label_w, gy = pg.y + 30;
    pg.svg.text(gx + nb * cw / 2, pg.y + 10, "beta (deg)", 10, "middle");
    for (int j = 0; j < nb; ++j)
      pg.svg.text(gx + (j + 0.5) * cw, gy - 4, label(std::round(bv[j] * 100) / 100), fs, "middle");
    for (int i = 0; i < na; ++i)
      pg.svg.text(gx - 6, gy + (i + 0.5) * ch + fs * 0.35, label(std::round(av[i] * 100) / 100), fs,
                  "end");
    pg.svg.text(gx - label_w + 4, gy + na * ch / 2, "alpha (deg)", 10, "middle",
                "transform=\"rotate(-90 " + c(gx - label_w + 4) + " " + c(gy + na * ch / 2) + ")\"");
    std::map<std::pair<long long, long long>, const UncertaintyRow*> at;
    for (const UncertaintyRow* u : us) at[{angle_key(u->alpha_deg), angle_key(u->beta_deg)}] = u;
    int i0 = na, i1 = -1, j0 = nb, j1 = -1;  // index box of the inside cells
    double a0 = 0, a1 = 0, b0 = 0, b1 = 0;
    for (int i = 0; i < na; ++i)
      for (int j = 0; j < nb; ++j) {
        const double x0 = gx + j * cw, y0 = gy + i * ch;
        auto it = at.find({angle_key(av[i]), angle_key(bv[j])});
        if (it == at.end()) {
          pg.svg.rect(x0, y0, cw, ch, "none", "stroke=\"#dddddd\" stroke-width=\"0.5\"");
          continue;
        }
        const UncertaintyRow* u = it->second;
        if (u->inside_domain) {
          if (i < i0) i0 = i, a0 = av[i];
          if (i > i1) i1 = i, a1 = av[i];
          if (j < j0) j0 = j, b0 = bv[j];
          if (j > j1) j1 = j, b1 = bv[j];
        }
        const Rgb col = viridis(cs.t(u->rms_px));
        const bool ok = std::isfinite(u->rms_px);
        pg.svg.raw("<g class=\"unc-cell\"><title>" +
                   xml_escape("alpha " + deg(u->alpha_deg) + ", beta " + deg(u->beta_deg) + ", sid " +
                              label(u->sid_mm) + " mm: rms " + fixed(u->rms_px, 4) + " px, max " +
                              fixed(u->max_px, 4) + " px, " +
                              (u->inside_domain ? "inside" : "outside") + " the domain") +
                   "</title>\n");
        pg.svg.rect(x0, y0, cw, ch, ok ? hex(col) : "#cccccc", "stroke=\"#ffffff\" stroke-width=\"0.8\"");
        pg.svg.text(x0 + cw / 2, y0 + ch / 2 + fs * 0.35, sig(u->rms_px), fs, "middle",
                    std::string("fill=\"") + (ok && dark(col) ? "#ffffff" : "#000000") + "\"");
        pg.svg.raw("</g>\n");
      }
    const double tx = gx + nb * cw + 90;
    if (i1 >= 0) {
      const double x0 = gx + j0 * cw, y0 = gy + i0 * ch, w = (j1 - j0 + 1) * cw, h = (i1 - i0 + 1) * ch;
      pg.svg.rect(x0, y0, w, h, "none", "class=\"domain\" stroke=\"#ffffff\" stroke-width=\"4\"");
      pg.svg.rect(x0, y0, w, h, "none", "stroke=\"#e8112d\" stroke-width=\"2.2\" stroke-dasharray=\"7 4\"");
      pg.svg.line(tx, gy + 6, tx + 22, gy + 6, "#e8112d", 2.2, "stroke-dasharray=\"7 4\"");
      pg.svg.text(tx + 28, gy + 10, "calibrated domain:", 10);
      pg.svg.text(tx + 28, gy + 24, "alpha " + deg(a0) + ".." + deg(a1) + ",", 10);
      pg.svg.text(tx + 28, gy + 38, "beta " + deg(b0) + ".." + deg(b1), 10);
    } else {
      pg.svg.text(tx, gy + 10, "no sampled orientation is inside the domain", 10);
    }
    const double h = std::max(110.0, na * ch);
    colour_bar(pg.svg, gx + nb * cw + 16, gy, h, cs, cs.log ? "px, 1 sigma (log)" : "px, 1 sigma");
    pg.y = gy + h + 8;
  }
}

void notes(Page& pg, const FitResult& fit) {
  if (fit.notes.empty()) return;
  pg.heading("Notes from the fitter");
  for (const std::string& n : fit.notes) pg.say("\u2022 " + n, 10);
}

}  // namespace

std::string fit_report_svg(const FitResult& fit, const std::string& title) {
  Page pg;
  pg.y += 10;
  pg.svg.text(kMargin, pg.y, title, 18, "start", "font-weight=\"bold\" class=\"title\"");
  pg.y += 8;
  pg.say("model " + std::string(model_kind_name(fit.model.kind)) + ": residual rms " +
             fixed(fit.rms_px, 3) + " px, mean " + fixed(fit.mean_px, 3) + " px, max " +
             fixed(fit.max_px, 3) + " px over " + std::to_string(fit.n_points) + " inlier points",
         11);
  pg.say(std::to_string(fit.n_params) + " parameters; " + std::to_string(fit.views.size()) +
             " views; " + std::to_string(fit.rejected.size()) + " points rejected as outliers; fit " +
             fixed(fit.seconds, 1) + " s",
         11);
  int held = 0;
  for (const ParamReport& p : fit.params) held += p.held;
  if (held)
    pg.say(std::to_string(held) + " parameter(s) held because the data cannot determine them "
                                  "(see the notes and the report JSON).",
           10);
  residual_grid(pg, fit);
  iteration_log(pg, fit);
  axis_check(pg, fit);
  cross_validation(pg, fit);
  uncertainty(pg, fit);
  flex_section(pg, fit);
  notes(pg, fit);
  return page_document(pg, title);
}

}  // namespace carm::fit
