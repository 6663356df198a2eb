// The SVG primitives of the carm reports (carm-fit's fit report, carm-check's and carm-diff's
// pages): a text builder with text/line/rect, plot frames and axes, the viridis colour scale
// and its bar, locale-independent number formatting, and a page that stacks headings and
// wrapped paragraphs. Header-only; every function is pure.
#pragma once

#include "plot/fit_report_svg.hpp"

#include <algorithm>
#include <cmath>
#include <locale>
#include <sstream>
#include <string>
#include <vector>

namespace carm::fit::plot {

constexpr double kPageW = 800, kMargin = 40;
constexpr double kContentW = kPageW - 2 * kMargin;

// Numbers independent of the global C/C++ locale.
inline std::string fixed(double v, int decimals) {
  if (!std::isfinite(v)) return "n/a";
  std::ostringstream os;
  os.imbue(std::locale::classic());
  os.setf(std::ios::fixed);
  os.precision(decimals);
  os << v;
  std::string s = os.str();
  if (s.find_first_not_of("-0.") == std::string::npos && s[0] == '-') s.erase(0, 1);
  return s;
}

// A tick or angle label: the shortest of 0..3 decimals that shows the value exactly enough.
inline std::string label(double v) {
  for (int d = 0; d <= 3; ++d)
    if (std::fabs(v - std::round(v * std::pow(10.0, d)) / std::pow(10.0, d)) <
        1e-9 * std::max(1.0, std::fabs(v)))
      return fixed(v, d);
  return fixed(v, 3);
}

inline std::string c(double v) { return fixed(v, 1); }  // a coordinate

// About three significant digits, at least two decimals (0.21, 0.0213, 12.30).
inline std::string sig(double v) {
  if (!std::isfinite(v) || v == 0) return fixed(v, 2);
  const int d = 2 - static_cast<int>(std::floor(std::log10(std::fabs(v))));
  return fixed(v, std::min(6, std::max(2, d)));
}

// Colour-blind-safe categorical colours (Okabe and Ito) for curves.
const char* const kPalette[] = {"#0072B2", "#D55E00", "#009E73", "#CC79A7",
                                "#E69F00", "#56B4E9", "#000000"};
constexpr int kPaletteN = 7;
const char* const kDashes[] = {"", "6 3", "2 2"};

// Viridis, sampled at 9 points: perceptually ordered and legible in grey print.
struct Rgb {
  double r, g, b;
};
const Rgb kViridis[] = {{68, 1, 84},     {71, 44, 122},   {59, 81, 139},
                        {44, 113, 142},  {33, 144, 141},  {39, 173, 129},
                        {92, 200, 99},   {170, 220, 50},  {253, 231, 37}};

inline Rgb viridis(double t) {
  t = std::min(1.0, std::max(0.0, t));
  const double x = t * 8.0;
  const int i = std::min(7, static_cast<int>(x));
  const double f = x - i;
  const Rgb& a = kViridis[i];
  const Rgb& b = kViridis[i + 1];
  return {a.r + f * (b.r - a.r), a.g + f * (b.g - a.g), a.b + f * (b.b - a.b)};
}

inline std::string hex(const Rgb& c) {
  static const char* d = "0123456789abcdef";
  std::string s = "#";
  for (double v : {c.r, c.g, c.b}) {
    const int k = static_cast<int>(std::lround(std::min(255.0, std::max(0.0, v))));
    s += d[k / 16];
    s += d[k % 16];
  }
  return s;
}

inline bool dark(const Rgb& c) { return 0.299 * c.r + 0.587 * c.g + 0.114 * c.b < 140; }

// The value -> colour scale of a heat map: linear from 0, or logarithmic when the values
// span more than 20x (uncertainty beyond the domain grows fast).
struct ColourScale {
  double lo = 0, hi = 1;
  bool log = false;
  double t(double v) const {
    if (!std::isfinite(v)) return 0;
    if (log) return (std::log10(std::max(v, lo)) - std::log10(lo)) / (std::log10(hi) - std::log10(lo));
    return (v - lo) / (hi - lo);
  }
};

inline ColourScale scale_for(const std::vector<double>& values, bool allow_log) {
  double mn = HUGE_VAL, mx = 0;
  for (double v : values)
    if (std::isfinite(v) && v > 0) {
      mn = std::min(mn, v);
      mx = std::max(mx, v);
    }
  ColourScale s;
  if (mx <= 0) return s;
  if (allow_log && mx / mn > 20) {
    s.log = true;
    s.lo = std::pow(10.0, std::floor(std::log10(mn)));
    s.hi = std::pow(10.0, std::ceil(std::log10(mx)));
    if (s.hi <= s.lo) s.hi = s.lo * 10;
  } else {
    // A finer ceiling than nice_ceil so that the colours use most of the map.
    const double p = std::pow(10.0, std::floor(std::log10(mx)));
    s.hi = 10 * p;
    for (double m : {1.0, 1.5, 2.0, 2.5, 3.0, 4.0, 5.0, 6.0, 8.0})
      if (m * p >= mx * (1 - 1e-12)) {
        s.hi = m * p;
        break;
      }
  }
  return s;
}

// Log-axis ticks: the decades, plus 2 and 5 when there are few decades.
inline std::vector<double> log_ticks(double lo, double hi) {
  std::vector<double> t;
  const int d0 = static_cast<int>(std::floor(std::log10(lo) + 1e-9));
  const int d1 = static_cast<int>(std::ceil(std::log10(hi) - 1e-9));
  const bool fine = d1 - d0 <= 2;
  for (int d = d0; d <= d1; ++d)
    for (double m : {1.0, 2.0, 5.0}) {
      if (m != 1.0 && !fine) continue;
      const double v = m * std::pow(10.0, d);
      if (v >= lo * (1 - 1e-9) && v <= hi * (1 + 1e-9)) t.push_back(v);
    }
  return t;
}

// Bounds of a log axis at 1, 2, 5 x 10^k around [lo, hi] (lo > 0), so that a curve that
// changes little still fills the plot.
inline void log_bounds(double lo, double hi, double* a, double* b) {
  const double steps[] = {1.0, 2.0, 5.0};
  double p = std::pow(10.0, std::floor(std::log10(lo) + 1e-9));
  *a = p;
  for (double m : steps)
    if (m * p <= lo * (1 + 1e-9)) *a = m * p;
  p = std::pow(10.0, std::floor(std::log10(hi) - 1e-9));
  *b = 10 * p;
  for (int i = 2; i >= 0; --i)
    if (steps[i] * p >= hi * (1 - 1e-9)) *b = steps[i] * p;
  if (*b <= *a) *b = *a * 2;
}

// Ticks of a log axis: log_ticks when they give three or more, else round linear steps.
inline std::vector<double> log_axis_ticks(double lo, double hi) {
  std::vector<double> t = log_ticks(lo, hi);
  if (t.size() >= 3) return t;
  // Few decades inside the range: add the 2s and 5s, then fall back to linear steps.
  t.clear();
  for (int d = static_cast<int>(std::floor(std::log10(lo) + 1e-9)); d <= std::ceil(std::log10(hi)); ++d)
    for (double m : {1.0, 2.0, 5.0}) {
      const double v = m * std::pow(10.0, d);
      if (v >= lo * (1 - 1e-9) && v <= hi * (1 + 1e-9)) t.push_back(v);
    }
  if (t.size() >= 3) return t;
  return nice_ticks(lo, hi, 4);
}

inline std::string tick_label(double v, bool /*log*/) {
  if (v == 0 || std::fabs(v) >= 1e-3) return label(v);
  // Below 0.001: enough decimals for two significant digits.
  const int d = 1 + static_cast<int>(std::ceil(-std::log10(std::fabs(v)) - 1e-9));
  return fixed(v, std::min(8, d));
}

// The SVG text being built, with the few primitives the page uses.
class Svg {
 public:
  void raw(const std::string& s) { out_ += s; }
  void text(double x, double y, const std::string& s, double size = 11,
            const char* anchor = "start", const std::string& extra = "") {
    out_ += "<text x=\"" + c(x) + "\" y=\"" + c(y) + "\" font-size=\"" + c(size) + "\"";
    if (std::string(anchor) != "start") out_ += std::string(" text-anchor=\"") + anchor + "\"";
    if (!extra.empty()) out_ += " " + extra;
    out_ += ">" + xml_escape(s) + "</text>\n";
  }
  void line(double x1, double y1, double x2, double y2, const std::string& stroke,
            double width = 1, const std::string& extra = "") {
    out_ += "<line x1=\"" + c(x1) + "\" y1=\"" + c(y1) + "\" x2=\"" + c(x2) + "\" y2=\"" +
            c(y2) + "\" stroke=\"" + stroke + "\" stroke-width=\"" + c(width) + "\"" +
            (extra.empty() ? "" : " " + extra) + "/>\n";
  }
  void rect(double x, double y, double w, double h, const std::string& fill,
            const std::string& extra = "") {
    out_ += "<rect x=\"" + c(x) + "\" y=\"" + c(y) + "\" width=\"" + c(w) + "\" height=\"" +
            c(h) + "\" fill=\"" + fill + "\"" + (extra.empty() ? "" : " " + extra) + "/>\n";
  }
  const std::string& str() const { return out_; }

 private:
  std::string out_;
};

// Maps data values to page coordinates along one axis (optionally logarithmic).
struct Axis {
  double lo = 0, hi = 1, p0 = 0, p1 = 1;
  bool log = false;
  double at(double v) const {
    double f;
    if (log) f = (std::log10(std::max(v, lo)) - std::log10(lo)) / (std::log10(hi) - std::log10(lo));
    else f = (v - lo) / (hi - lo);
    f = std::min(1.0, std::max(0.0, f));
    return p0 + f * (p1 - p0);
  }
};

// A plot frame: grid, ticks, labels. x runs left to right, y bottom to top.
inline void frame(Svg& s, const Axis& x, const Axis& y, const std::vector<double>& xt,
           const std::vector<double>& yt, const std::string& xlabel, const std::string& ylabel) {
  const double l = x.p0, r = x.p1, b = y.p0, t = y.p1;
  for (double v : yt) {
    const double py = y.at(v);
    s.line(l, py, r, py, "#dddddd", 0.6);
    s.line(l - 4, py, l, py, "#333333", 1);
    s.text(l - 6, py + 3.5, tick_label(v, y.log), 10, "end");
  }
  for (double v : xt) {
    const double px = x.at(v);
    s.line(px, t, px, b, "#eeeeee", 0.6);
    s.line(px, b, px, b + 4, "#333333", 1);
    s.text(px, b + 15, tick_label(v, x.log), 10, "middle");
  }
  s.rect(l, t, r - l, b - t, "none", "stroke=\"#333333\" stroke-width=\"1\"");
  s.text(0.5 * (l + r), b + 30, xlabel, 11, "middle");
  const double ly = 0.5 * (t + b);
  s.text(l - 38, ly, ylabel, 11, "middle",
         "transform=\"rotate(-90 " + c(l - 38) + " " + c(ly) + ")\"");
}

// A marker for curve point i of series k: circle, square, triangle, diamond in turn.
inline void marker(Svg& s, int shape, double x, double y, const std::string& colour, double r,
            const std::string& cls, const std::string& tip) {
  const std::string attrs = "class=\"" + cls + "\" fill=\"" + colour + "\"";
  const std::string t = tip.empty() ? "" : "<title>" + xml_escape(tip) + "</title>";
  switch (shape % 4) {
    case 0:
      s.raw("<circle " + attrs + " cx=\"" + c(x) + "\" cy=\"" + c(y) + "\" r=\"" + c(r) + "\">" + t + "</circle>\n");
      break;
    case 1:
      s.raw("<rect " + attrs + " x=\"" + c(x - r) + "\" y=\"" + c(y - r) + "\" width=\"" + c(2 * r) +
            "\" height=\"" + c(2 * r) + "\">" + t + "</rect>\n");
      break;
    case 2:
      s.raw("<polygon " + attrs + " points=\"" + c(x) + "," + c(y - 1.2 * r) + " " + c(x + 1.1 * r) +
            "," + c(y + 0.8 * r) + " " + c(x - 1.1 * r) + "," + c(y + 0.8 * r) + "\">" + t + "</polygon>\n");
      break;
    default:
      s.raw("<polygon " + attrs + " points=\"" + c(x) + "," + c(y - 1.3 * r) + " " + c(x + 1.3 * r) +
            "," + c(y) + " " + c(x) + "," + c(y + 1.3 * r) + " " + c(x - 1.3 * r) + "," + c(y) + "\">" + t +
            "</polygon>\n");
  }
}

// A vertical colour bar with ticks; returns nothing, occupies (x, y, 14 x h) plus labels.
inline void colour_bar(Svg& s, double x, double y, double h, const ColourScale& cs,
                const std::string& unit) {
  const int steps = 40;
  for (int i = 0; i < steps; ++i) {
    const double f0 = static_cast<double>(i) / steps;
    s.rect(x, y + h * (1 - f0 - 1.0 / steps), 14, h / steps + 0.3, hex(viridis(f0 + 0.5 / steps)));
  }
  s.rect(x, y, 14, h, "none", "stroke=\"#333333\" stroke-width=\"0.8\"");
  const std::vector<double> ticks = cs.log ? log_ticks(cs.lo, cs.hi) : nice_ticks(cs.lo, cs.hi, 4);
  for (double v : ticks) {
    const double py = y + h * (1 - cs.t(v));
    s.line(x + 14, py, x + 18, py, "#333333", 1);
    s.text(x + 20, py + 3.5, tick_label(v, cs.log), 10);
  }
  s.text(x, y - 10, unit, 10, "start");
}

// A key that identifies values that agree to 0.005 deg / 0.5 mm.
inline long long angle_key(double deg) { return std::llround(deg * 200.0); }
inline long long sid_key(double mm) { return std::llround(mm * 2.0); }

inline std::string deg(double v) { return label(std::round(v * 100.0) / 100.0) + "\u00b0"; }

// Wraps text at spaces into lines of at most `width` characters.
inline std::vector<std::string> wrap(const std::string& t, std::size_t width) {
  std::vector<std::string> lines;
  std::istringstream in(t);
  std::string word, cur;
  while (in >> word) {
    if (!cur.empty() && cur.size() + 1 + word.size() > width) {
      lines.push_back(cur);
      cur.clear();
    }
    cur += (cur.empty() ? "" : " ") + word;
  }
  if (!cur.empty()) lines.push_back(cur);
  return lines;
}

struct Page {
  Svg svg;
  double y = kMargin;

  void heading(const std::string& t) {
    y += 26;
    svg.text(kMargin, y, t, 15, "start", "font-weight=\"bold\"");
    y += 8;
  }
  // One paragraph, wrapped to the content width (about 0.55 em per character).
  void say(const std::string& t, double size = 11, const std::string& extra = "") {
    const auto width = static_cast<std::size_t>(kContentW / (0.5 * size));
    for (const std::string& line : wrap(t, width)) {
      y += size + 5;
      svg.text(kMargin, y, line, size, "start", extra);
    }
  }
  void omitted(const std::string& why) { say(why, 11, "class=\"omitted\" font-style=\"italic\" fill=\"#555555\""); }
};

// The finished document around a page's content: 800 units wide, printed at A4 width.
inline std::string page_document(const Page& pg, const std::string& title) {
  const double h = std::ceil(pg.y + kMargin);
  std::string out = "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n";
  out += "<svg xmlns=\"http://www.w3.org/2000/svg\" version=\"1.1\" viewBox=\"0 0 " + c(kPageW) +
         " " + c(h) + "\" width=\"210mm\" height=\"" + fixed(210.0 * h / kPageW, 1) +
         "mm\" font-family=\"DejaVu Sans, Helvetica, Arial, sans-serif\" fill=\"#000000\">\n";
  out += "<title>" + xml_escape(title) + "</title>\n";
  out += "<rect x=\"0\" y=\"0\" width=\"" + c(kPageW) + "\" height=\"" + c(h) + "\" fill=\"#ffffff\"/>\n";
  out += pg.svg.str();
  out += "</svg>\n";
  return out;
}

}  // namespace carm::fit::plot
