#include "plot/flex_terms.hpp"

#include <map>

namespace carm::fit::plot {

std::vector<FlexTermRow> flex_term_rows(const FitResult& fit) {
  std::vector<FlexTermRow> rows;
  if (fit.model.kind != ModelKind::Flex) return rows;
  std::map<std::string, const ParamReport*> table;
  for (const ParamReport& p : fit.params) table[p.name] = &p;
  const FlexTerms& flex = fit.model.flex;
  for (int ch = 0; ch < kFlexChannels; ++ch)
    for (std::size_t j = 0; j < flex.coef[ch].size(); ++j) {
      FlexTermRow r;
      r.channel = ch;
      r.term = static_cast<int>(j);
      r.term_name = flex.basis.term_name(r.term);
      r.name = std::string("flex.") + flex_channel_name(ch) + "[" + r.term_name + "]";
      r.value = flex.coef[ch][j];
      auto it = table.find(r.name);
      if (it != table.end()) {
        r.in_table = true;
        r.sigma = it->second->sigma;
        r.held = it->second->held;
        r.why = it->second->why;
      }
      rows.push_back(r);
    }
  return rows;
}

const char* flex_channel_unit(int channel) {
  if (channel >= kFlexRotX && channel <= kFlexRotZ) return "rad";
  if (channel >= kFlexTX && channel <= kFlexTZ) return "mm";
  if (channel == kFlexSkew) return "px";
  return "1";
}

double flex_channel_value(const FlexTerms& flex, int channel, double alpha_deg, double beta_deg) {
  if (channel < 0 || channel >= kFlexChannels) return 0.0;
  return flex_channel_sums(flex.coef, flex.basis.eval(alpha_deg, beta_deg))[channel];
}

}  // namespace carm::fit::plot
