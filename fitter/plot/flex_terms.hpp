// The fitted flex terms of a FitResult (MODEL.md "Beyond the paper: flex") as rows: one per
// channel and basis term, with the parameter table's sigma and hold when it has the row
// (named "flex.<channel>[<term>]"). Shared by the report SVG (fit_report_svg) and carm-fit's
// report JSON, so that both name and read the terms alike.
#pragma once

#include "calib/calibrate.hpp"
#include "model/model.hpp"  // FlexTerms, flex_channel_name, flex_basis_name

#include <string>
#include <vector>

namespace carm::fit::plot {

struct FlexTermRow {
  int channel = 0;    // FlexChannel
  int term = 0;       // index in the basis
  std::string name;   // "flex.rot.x[gx]", the parameter table's name
  std::string term_name;  // "gx"
  double value = 0;   // the coefficient, in the channel's unit (flex_channel_unit)
  bool in_table = false;  // the parameter table has this row; else sigma and held unknown
  double sigma = 0;   // 1 sigma from the covariance (0 when held)
  bool held = false;
  std::string why;    // when held: the reason
};

// The rows of fit.model.flex in storage order (channel, then term); empty unless the model
// kind is Flex.
std::vector<FlexTermRow> flex_term_rows(const FitResult& fit);

// The unit of a channel's coefficients: "rad", "mm", "1" (focal, aspect: relative) or "px".
const char* flex_channel_unit(int channel);

// The value of channel `channel` at (alpha, beta): sum of coef[j] * basis term j.
double flex_channel_value(const FlexTerms& flex, int channel, double alpha_deg, double beta_deg);

}  // namespace carm::fit::plot
