// carm-check's outputs: the report (JSON, docs/check.md) and its plots (one SVG page drawn
// with the fit report's primitives, plot/svg_page.hpp).
#pragma once

#include "check.hpp"

#include <string>

namespace carm::fit {

struct CheckContext {
  std::string model_path, input_path, tool_version;
  std::string model_kind;  // ModelFile::kind_name()
  CheckThresholds limits;
  double pixel_pitch_mm = 0;  // the model's
};

std::string check_report_json(const CheckResult& r, const CheckContext& ctx);
std::string check_report_svg(const CheckResult& r, const CheckContext& ctx);
// The lines carm-check prints: one per view, then the overall figures and the verdict.
std::string check_summary_text(const CheckResult& r);

}  // namespace carm::fit
