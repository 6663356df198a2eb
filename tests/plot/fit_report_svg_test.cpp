// fit_report_svg() on hand-built results whose numbers are known (the paper's Table 1):
// one cell per view carrying the view's max, curves with one point per iteration, omitted
// sections with their reason, XML escaping, determinism, and the tick helpers.
#include "plot/fit_report_svg.hpp"
#include "plot_samples.hpp"

#include <gtest/gtest.h>

#include <locale>
#include <map>
#include <regex>
#include <string>
#include <vector>

namespace carm::fit {
namespace {

using test::count;

// The text between each `open` and the next `close`.
std::vector<std::string> chunks(const std::string& s, const std::string& open,
                                const std::string& close) {
  std::vector<std::string> out;
  for (std::size_t p = s.find(open); p != std::string::npos; p = s.find(open, p + 1)) {
    const std::size_t e = s.find(close, p);
    out.push_back(s.substr(p, e == std::string::npos ? std::string::npos : e - p));
  }
  return out;
}

// The number of "x,y" pairs in a points="..." attribute.
int n_points(const std::string& element) {
  const std::size_t p = element.find("points=\"");
  if (p == std::string::npos) return -1;
  const std::size_t e = element.find('"', p + 8);
  const std::string pts = element.substr(p + 8, e - p - 8);
  static const std::regex pair(R"((-?[0-9.]+),(-?[0-9.]+))");
  return static_cast<int>(std::distance(std::sregex_iterator(pts.begin(), pts.end(), pair),
                                        std::sregex_iterator()));
}

TEST(FitReportSvg, OneCellPerViewWithThePapersMaxValue) {
  const FitResult fit = test::sample_fit();
  const std::string svg = fit_report_svg(fit, "t");
  const std::vector<std::string> cells = chunks(svg, "<g class=\"cell\">", "</g>");
  ASSERT_EQ(cells.size(), 54u);  // 7 x 8 orientations, two held out
  // Each cell's tooltip names its view; its printed max must be the paper's Table 1 text.
  std::map<int, std::string> seen;
  static const std::regex view_re(R"(view ([0-9]+):)");
  static const std::regex max_re(R"(class="max"[^>]*>([^<]*)</text>)");
  for (const std::string& cell : cells) {
    std::smatch v, m;
    ASSERT_TRUE(std::regex_search(cell, v, view_re)) << cell;
    ASSERT_TRUE(std::regex_search(cell, m, max_re)) << cell;
    seen[std::stoi(v[1])] = m[1];
  }
  ASSERT_EQ(seen.size(), 54u);
  int index = 0;
  for (int ia = 0; ia < 7; ++ia)
    for (int ib = 0; ib < 8; ++ib, ++index) {
      if (test::held_out(ia, ib)) {
        EXPECT_EQ(seen.count(index), 0u) << "held-out view " << index << " has a cell";
        continue;
      }
      EXPECT_EQ(seen[index], test::kTable1MaxText[ia][ib]) << "alpha " << test::kAlphas[ia]
                                                           << " beta " << test::kBetas[ib];
    }
}

TEST(FitReportSvg, CellsFollowTheGridOrderAndHeldOutCellsAreBlank) {
  const std::string svg = fit_report_svg(test::sample_fit(), "t");
  const std::vector<std::string> cells = chunks(svg, "<g class=\"cell\">", "</g>");
  // Row-major over alpha ascending, beta ascending: x grows within a row, y down the rows.
  static const std::regex xy(R"re(<rect x="([0-9.]+)" y="([0-9.]+)")re");
  std::vector<std::pair<double, double>> pos;
  for (const std::string& c : cells) {
    std::smatch m;
    ASSERT_TRUE(std::regex_search(c, m, xy));
    pos.push_back({std::stod(m[1]), std::stod(m[2])});
  }
  int k = 0;
  double first_x = 0, step_x = 0, row0_y = pos[0].second, step_y = 0;
  for (int ia = 0; ia < 7; ++ia)
    for (int ib = 0; ib < 8; ++ib) {
      if (test::held_out(ia, ib)) continue;
      if (ia == 0 && ib == 0) first_x = pos[k].first;
      if (ia == 0 && ib == 1) step_x = pos[k].first - first_x;
      if (ia == 1 && ib == 0) step_y = pos[k].second - row0_y;
      if (step_x > 0) { EXPECT_NEAR(pos[k].first, first_x + ib * step_x, 0.11) << k; }
      if (step_y > 0) { EXPECT_NEAR(pos[k].second, row0_y + ia * step_y, 0.11) << k; }
      ++k;
    }
  EXPECT_GT(step_x, 0);
  EXPECT_GT(step_y, 0);
}

TEST(FitReportSvg, OffGridOrientationsStillFitThePage) {
  // 60 views at distinct random-looking angles: 60 x 60 sparse grid, no numbers, on the page.
  FitResult fit;
  for (int k = 0; k < 60; ++k) {
    ViewReport v;
    v.dataset_index = k;
    v.alpha_deg = -40 + 1.37 * k;
    v.beta_deg = 35 - 1.13 * ((k * 7) % 60);
    v.sid_mm = 1000;
    v.n_points = 100;
    v.mean_px = 0.01 * k;
    v.max_px = 0.03 * k;
    fit.views.push_back(v);
  }
  const std::string svg = fit_report_svg(fit, "t");
  EXPECT_EQ(count(svg, "<g class=\"cell\">"), 60);
  EXPECT_EQ(count(svg, "class=\"max\""), 0);
  EXPECT_NE(svg.find("Too many distinct angles"), std::string::npos);
  static const std::regex xw(R"re(<rect x="([0-9.]+)" y="[0-9.]+" width="([0-9.]+)")re");
  for (auto it = std::sregex_iterator(svg.begin(), svg.end(), xw); it != std::sregex_iterator(); ++it)
    EXPECT_LE(std::stod((*it)[1]) + std::stod((*it)[2]), 800.0) << (*it)[0];
}

TEST(FitReportSvg, ViewsWithRejectedPointsAreMarked) {
  const FitResult fit = test::sample_fit();
  int with_rejected = 0;
  for (const ViewReport& v : fit.views) with_rejected += v.n_rejected > 0;
  ASSERT_GT(with_rejected, 0);
  const std::string svg = fit_report_svg(fit, "t");
  EXPECT_EQ(count(svg, "class=\"rejected\""), with_rejected);
  for (const std::string& cell : chunks(svg, "<g class=\"cell\">", "</g>"))
    EXPECT_EQ(cell.find(", 0 rejected") == std::string::npos,
              cell.find("class=\"rejected\"") != std::string::npos)
        << cell;
}

TEST(FitReportSvg, OneCurvePerStageWithOnePointPerIteration) {
  const FitResult fit = test::sample_fit();
  const std::string svg = fit_report_svg(fit, "t");
  const std::vector<std::string> curves = chunks(svg, "<polyline class=\"lm-curve\"", "/>");
  ASSERT_EQ(curves.size(), 3u);
  EXPECT_EQ(n_points(curves[0]), 4);   // m2.stage1
  EXPECT_EQ(n_points(curves[1]), 11);  // m2: the paper's 11 iterations
  EXPECT_EQ(n_points(curves[2]), 3);   // m2.refit1
  EXPECT_EQ(count(svg, "class=\"lm-point\""), static_cast<int>(fit.log.size()));
  // Log y axis: rms falls, so y (page, downwards) grows along each curve.
  static const std::regex pair(R"((-?[0-9.]+),(-?[0-9.]+))");
  const std::string& c = curves[1];
  double prev = -1;
  for (auto it = std::sregex_iterator(c.begin(), c.end(), pair); it != std::sregex_iterator(); ++it) {
    const double y = std::stod((*it)[2]);
    EXPECT_GE(y, prev);  // the last iterations converge: equal to 0.1 unit
    prev = y;
  }
}

TEST(FitReportSvg, ARestartedStageIsANewCurve) {
  // The per-view baseline solves each view on its own: one stage name, many solves.
  FitResult fit;
  for (int run = 0; run < 5; ++run)
    for (int i = 1; i <= 2 + run; ++i) {
      IterationLog it;
      it.stage = "per-view";
      it.iteration = i;
      it.rms_px = 1.0 / i;
      fit.log.push_back(it);
    }
  const std::string svg = fit_report_svg(fit, "t");
  const std::vector<std::string> curves = chunks(svg, "<polyline class=\"lm-curve\"", "/>");
  ASSERT_EQ(curves.size(), 5u);
  for (int run = 0; run < 5; ++run) EXPECT_EQ(n_points(curves[run]), 2 + run);
  EXPECT_NE(svg.find("per-view (5 solves, 20 it.)"), std::string::npos);
}

TEST(FitReportSvg, EmptyCrossValidationIsOmittedWithTheReason) {
  const std::string m1 = fit_report_svg(test::sample_fit_m1(), "t");
  EXPECT_NE(m1.find("no cross-validation: model m1"), std::string::npos);
  EXPECT_EQ(m1.find("cv-curve"), std::string::npos);
  EXPECT_EQ(m1.find("cv-point"), std::string::npos);

  FitResult m2 = test::sample_fit();
  m2.cv.clear();
  const std::string s = fit_report_svg(m2, "t");
  EXPECT_NE(s.find("no cross-validation: model m2 used degrees (2, 3)"), std::string::npos);
}

TEST(FitReportSvg, CrossValidationCurvesAndTheChosenDegree) {
  const std::string svg = fit_report_svg(test::sample_fit(), "t");
  EXPECT_EQ(count(svg, "class=\"cv-point\""), 25);
  const std::vector<std::string> curves = chunks(svg, "<polyline class=\"cv-curve\"", "/>");
  ASSERT_EQ(curves.size(), 5u);  // one per v0 degree
  for (const std::string& c : curves) EXPECT_EQ(n_points(c), 5);
  EXPECT_EQ(count(svg, "class=\"cv-chosen\""), 1);
  EXPECT_NE(svg.find("chosen: (2, 3)"), std::string::npos);
}

TEST(FitReportSvg, AxisPlotLeavesOutZeroAnglesAndSaysSo) {
  const FitResult fit = test::sample_fit();
  int a0 = 0, b0 = 0;
  for (const AxisCheckRow& r : fit.axis_check) {
    a0 += r.alpha_deg == 0;
    b0 += r.beta_deg == 0;
  }
  const std::string svg = fit_report_svg(fit, "t");
  const int n = static_cast<int>(fit.axis_check.size());
  EXPECT_EQ(count(svg, "class=\"angle-alpha\""), n);
  EXPECT_EQ(count(svg, "class=\"angle-beta\""), n);
  EXPECT_EQ(count(svg, "class=\"axis-alpha\""), n - a0);
  EXPECT_EQ(count(svg, "class=\"axis-beta\""), n - b0);
  EXPECT_NE(svg.find(std::to_string(a0) + " with alpha = 0, " + std::to_string(b0) +
                     " with beta = 0"),
            std::string::npos);
}

TEST(FitReportSvg, UncertaintyGridAndDomainBoundary) {
  const FitResult fit = test::sample_fit();
  const std::string svg = fit_report_svg(fit, "t");
  EXPECT_EQ(count(svg, "<g class=\"unc-cell\">"), 25);
  EXPECT_EQ(count(svg, "class=\"domain\""), 1);
  EXPECT_NE(svg.find("alpha -30\u00b0..30\u00b0,"), std::string::npos);
  EXPECT_NE(svg.find("beta -45\u00b0..30\u00b0"), std::string::npos);

  FitResult none = fit;
  none.uncertainty.clear();
  const std::string s = fit_report_svg(none, "t");
  EXPECT_EQ(s.find("unc-cell"), std::string::npos);
  EXPECT_NE(s.find("no projection uncertainty"), std::string::npos);
}

TEST(FitReportSvg, EmptyResultOmitsEverySectionWithAReason) {
  const std::string svg = fit_report_svg(FitResult{}, "empty");
  EXPECT_EQ(count(svg, "class=\"omitted\""), 5);
  EXPECT_NE(svg.find("no per-view residuals"), std::string::npos);
  EXPECT_NE(svg.find("no iteration log"), std::string::npos);
  EXPECT_NE(svg.find("no axis check"), std::string::npos);
  EXPECT_NE(svg.find("no cross-validation: model m2"), std::string::npos);  // Model's default kind
  EXPECT_NE(svg.find("no projection uncertainty"), std::string::npos);
  EXPECT_EQ(svg.find("<polyline"), std::string::npos);
}

TEST(FitReportSvg, TextIsEscapedForXml) {
  FitResult fit = test::sample_fit();
  fit.log[0].stage = fit.log[1].stage = fit.log[2].stage = fit.log[3].stage = "s<1>&\"q\"";
  fit.notes.push_back("a note with <tags> & 'quotes'");
  const std::string svg = fit_report_svg(fit, "Room <3> & \"C-arm\" 'B'\x01\xff\xc3\xa9");
  EXPECT_NE(svg.find("Room &lt;3&gt; &amp; &quot;C-arm&quot; &apos;B&apos;??\xc3\xa9"),
            std::string::npos);
  EXPECT_NE(svg.find("s&lt;1&gt;&amp;&quot;q&quot;"), std::string::npos);
  EXPECT_NE(svg.find("a note with &lt;tags&gt; &amp; &apos;quotes&apos;"), std::string::npos);
  EXPECT_EQ(svg.find("<3>"), std::string::npos);
  EXPECT_EQ(svg.find("<tags>"), std::string::npos);
  EXPECT_EQ(svg.find('\x01'), std::string::npos);
  EXPECT_EQ(svg.find('\xff'), std::string::npos);
}

TEST(FitReportSvg, XmlEscapeReplacesInvalidUtf8) {
  EXPECT_EQ(plot::xml_escape("a&b"), "a&amp;b");
  EXPECT_EQ(plot::xml_escape("\xc3\xa9\xe2\x82\xac\xf0\x9f\x99\x82"), "\xc3\xa9\xe2\x82\xac\xf0\x9f\x99\x82");
  EXPECT_EQ(plot::xml_escape("\xc0\xaf"), "??");          // overlong '/'
  EXPECT_EQ(plot::xml_escape("\xed\xa0\x80"), "???");     // a UTF-16 surrogate
  EXPECT_EQ(plot::xml_escape("\xe2\x82"), "??");          // truncated sequence
  EXPECT_EQ(plot::xml_escape("tab\tok\x1b"), "tab\tok?");
}

TEST(FitReportSvg, DeterministicAndLocaleIndependent) {
  const FitResult fit = test::sample_fit();
  const std::string a = fit_report_svg(fit, "t");
  const std::string b = fit_report_svg(fit, "t");
  EXPECT_EQ(a, b);
  // A comma-decimal, digit-grouping global locale must not leak into the numbers.
  struct Comma : std::numpunct<char> {
    char do_decimal_point() const override { return ','; }
    char do_thousands_sep() const override { return '\''; }
    std::string do_grouping() const override { return "\3"; }
  };
  std::locale::global(std::locale(std::locale::classic(), new Comma));
  const std::string c = fit_report_svg(fit, "t");
  std::locale::global(std::locale::classic());
  EXPECT_EQ(a, c);
}

TEST(FitReportSvg, PageIsA4WidthWithAViewBox) {
  const std::string svg = fit_report_svg(test::sample_fit(), "t");
  EXPECT_EQ(svg.rfind("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<svg ", 0), 0u);
  EXPECT_NE(svg.find("viewBox=\"0 0 800.0 "), std::string::npos);
  EXPECT_NE(svg.find("width=\"210mm\""), std::string::npos);
  EXPECT_EQ(svg.find("<script"), std::string::npos);
  EXPECT_EQ(svg.find("href"), std::string::npos);
}

TEST(NiceTicks, RoundNumbersInsideTheRange) {
  EXPECT_EQ(plot::nice_ticks(0, 1.73, 4), (std::vector<double>{0, 0.5, 1, 1.5}));
  EXPECT_EQ(plot::nice_ticks(-52.5, 52.5, 6), (std::vector<double>{-40, -20, 0, 20, 40}));
  EXPECT_EQ(plot::nice_ticks(0, 12, 8), (std::vector<double>{0, 2, 4, 6, 8, 10, 12}));
  EXPECT_EQ(plot::nice_ticks(0.96, 1.04, 4).size(), 5u);  // 0.96, 0.98, 1.00, 1.02, 1.04
  EXPECT_DOUBLE_EQ(plot::nice_ceil(1.73), 2.0);
  EXPECT_DOUBLE_EQ(plot::nice_ceil(0.21), 0.25);
  EXPECT_DOUBLE_EQ(plot::nice_ceil(0.63), 1.0);
  EXPECT_DOUBLE_EQ(plot::nice_ceil(0), 1.0);
}

}  // namespace
}  // namespace carm::fit
