// Section 6 of the fit report SVG (plot/flex_section.cpp) on hand-built results: the flex
// cross-validation chart places each candidate at its held-out mean and marks the base and
// the chosen one; one panel per non-zero channel; the free terms with their sigmas; nothing
// of it for fits that did not try flex. flex_channel_value against the gravity basis written
// out by hand from MODEL.md.
#include "plot/fit_report_svg.hpp"
#include "plot/flex_terms.hpp"
#include "plot_samples.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <regex>
#include <string>
#include <vector>

namespace carm::fit {
namespace {

using test::count;

double attr(const std::string& element, const std::string& name) {
  const std::regex re(" " + name + "=\"(-?[0-9.]+)\"");
  std::smatch m;
  if (!std::regex_search(element, m, re)) return NAN;
  return std::stod(m[1]);
}

// The opening tag of the first element with class `cls` whose text after it contains `tip`.
std::string element_with(const std::string& svg, const std::string& cls, const std::string& tip) {
  for (std::size_t p = svg.find("class=\"" + cls + "\""); p != std::string::npos;
       p = svg.find("class=\"" + cls + "\"", p + 1)) {
    const std::size_t open = svg.rfind('<', p), close = svg.find("</", p);
    if (svg.substr(open, close - open).find(tip) != std::string::npos)
      return svg.substr(open, svg.find('>', p) - open + 1);
  }
  return "";
}

TEST(FlexSectionSvg, EachCandidateAtItsHeldOutMeanWithTheBaseAndTheChoiceMarked) {
  const std::string svg = fit_report_svg(test::sample_fit_flex(), "t");
  ASSERT_NE(svg.find("6. Flex"), std::string::npos);
  EXPECT_EQ(count(svg, "class=\"flex-cv-point\""), 4);
  EXPECT_EQ(count(svg, "class=\"flex-cv-chosen\""), 1);
  EXPECT_EQ(count(svg, "class=\"flex-cv-base\""), 1);
  // Candidates that are not the base are circles at (cx, cy); the base is a square.
  const std::string g1 = element_with(svg, "flex-cv-point", "gravity order 1:");
  const std::string g2 = element_with(svg, "flex-cv-point", "gravity order 2:");
  const std::string as = element_with(svg, "flex-cv-point", "aspect+skew:");
  const std::string base = element_with(svg, "flex-cv-point", "m2:");
  ASSERT_FALSE(g1.empty() || g2.empty() || as.empty() || base.empty()) << svg;
  EXPECT_EQ(base.rfind("<rect", 0), 0u) << base;
  // The x axis is linear from 0: positions in the ratio of the held-out means.
  const std::string chosen = element_with(svg, "flex-cv-chosen", "");
  const double x0 = attr(chosen, "cx") - attr(g1, "cx");
  EXPECT_NEAR(x0, 0.0, 0.05);
  EXPECT_NEAR(attr(chosen, "cy"), attr(g1, "cy"), 0.05);
  const std::string axis_rect = element_with(svg, "flex-cv-base", "");
  const double base_x = attr(axis_rect, "x1");
  EXPECT_NEAR(base_x, attr(base, "x") + attr(base, "width") / 2, 0.1);
  // x = p0 + v / vmax * w: (x(0.13) - x(0.12)) / (x(0.49) - x(0.12)) = 0.01 / 0.37.
  EXPECT_NEAR((attr(g2, "cx") - attr(g1, "cx")) / (attr(as, "cx") - attr(g1, "cx")), 0.01 / 0.37, 0.01);
  EXPECT_NE(svg.find("chosen: gravity order 1 (red circle), 0.120 px held-out mean against the "
                     "base&apos;s 0.500 px."),
            std::string::npos);
}

TEST(FlexSectionSvg, OnePanelPerNonZeroChannelAndTheFreeTermsWithSigmas) {
  const std::string svg = fit_report_svg(test::sample_fit_flex(), "t");
  // rot.x and t.y; focal's coefficients are all 0.
  EXPECT_EQ(count(svg, "<g class=\"flex-panel\">"), 2);
  EXPECT_NE(svg.find("<title>flex.rot.x</title>"), std::string::npos);
  EXPECT_NE(svg.find("<title>flex.t.y</title>"), std::string::npos);
  EXPECT_EQ(svg.find("<title>flex.focal</title>"), std::string::npos);
  EXPECT_EQ(count(svg, "class=\"flex-curve\""), 2 * 3);  // three betas each
  // The terms held in the parameter table (the constants) and the untabled zeros are left
  // out: 3 + 3 rows.
  EXPECT_EQ(count(svg, "<g class=\"flex-term\">"), 6);
  EXPECT_NE(svg.find("<title>flex.rot.x[gz] = -0.007 \u00b1 7e-05 rad</title>"), std::string::npos);
  EXPECT_NE(svg.find("<title>flex.t.y[gx] = 0.19 \u00b1 0.0019 mm</title>"), std::string::npos);
  EXPECT_EQ(svg.find("flex.rot.x[1] ="), std::string::npos);
  EXPECT_NE(svg.find("2 term(s) held"), std::string::npos);
  EXPECT_EQ(count(svg, "class=\"flex-untabled\""), 1);  // the 4 focal terms
}

TEST(FlexSectionSvg, AbsentWhenFlexWasNotTriedAndTermlessWhenTheRigidModelWasKept) {
  for (const FitResult& fit : {test::sample_fit(), test::sample_fit_m1(), FitResult{}}) {
    const std::string svg = fit_report_svg(fit, "t");
    EXPECT_EQ(svg.find("6. Flex"), std::string::npos);
    EXPECT_EQ(svg.find("flex-"), std::string::npos);
  }
  const std::string kept = fit_report_svg(test::sample_fit_flex_rejected(), "t");
  EXPECT_NE(kept.find("6. Flex"), std::string::npos);
  EXPECT_EQ(count(kept, "class=\"flex-cv-point\""), 4);
  EXPECT_NE(element_with(kept, "flex-cv-chosen", "").find("<circle"), std::string::npos);
  EXPECT_NE(kept.find("no flex terms: model m2 was kept"), std::string::npos);
  EXPECT_NE(kept.find("chosen: the rigid base m2"), std::string::npos);
  EXPECT_EQ(kept.find("flex-panel"), std::string::npos);
}

TEST(FlexTerms, ChannelValueIsTheGravityBasisOfModelMd) {
  // gravity_ref z, alpha axis y: g = Rx(beta)^T Ry(alpha)^T z
  //   = (-sin a, sin b cos a, cos b cos a); rot.x = c1 gx + c2 gy + c3 gz.
  const FitResult fit = test::sample_fit_flex();
  const std::vector<double>& k = fit.model.flex.coef[kFlexRotX];
  for (double a : {-30.0, -5.0, 0.0, 12.0, 30.0})
    for (double b : {-45.0, 0.0, 20.0}) {
      const double ar = a * M_PI / 180, br = b * M_PI / 180;
      const double want = k[0] + k[1] * -std::sin(ar) + k[2] * std::sin(br) * std::cos(ar) +
                          k[3] * std::cos(br) * std::cos(ar);
      EXPECT_NEAR(plot::flex_channel_value(fit.model.flex, kFlexRotX, a, b), want, 1e-15)
          << a << " " << b;
    }
  EXPECT_EQ(plot::flex_channel_value(fit.model.flex, kFlexSkew, 10, 10), 0.0);  // absent channel
}

TEST(FlexTerms, RowsCarryTheParameterTablesSigmaAndHold) {
  const std::vector<plot::FlexTermRow> rows = plot::flex_term_rows(test::sample_fit_flex());
  ASSERT_EQ(rows.size(), 12u);  // rot.x, t.y, focal: 4 terms each, storage order
  EXPECT_EQ(rows[0].name, "flex.rot.x[1]");
  EXPECT_TRUE(rows[0].in_table && rows[0].held);
  EXPECT_EQ(rows[3].name, "flex.rot.x[gz]");
  EXPECT_DOUBLE_EQ(rows[3].value, -7.0e-3);
  EXPECT_DOUBLE_EQ(rows[3].sigma, 7.0e-5);
  EXPECT_FALSE(rows[3].held);
  EXPECT_EQ(rows[8].name, "flex.focal[1]");
  EXPECT_FALSE(rows[8].in_table);
  EXPECT_TRUE(plot::flex_term_rows(test::sample_fit()).empty());  // not a flex model
}

}  // namespace
}  // namespace carm::fit
