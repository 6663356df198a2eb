// carm-diff's outputs: the report (JSON) and the heat maps over (alpha, beta), one per SID
// (SVG, drawn with plot/svg_page.hpp). Format: docs/check.md.
#pragma once

#include "model_diff.hpp"

#include <string>

namespace carm::fit {

std::string diff_report_json(const ModelDiff& d, const std::string& a_path,
                             const std::string& b_path, const std::string& tool_version);
std::string diff_report_svg(const ModelDiff& d, const std::string& a_path,
                            const std::string& b_path);
// What carm-diff prints: the common domain, the largest difference and where, the mean.
std::string diff_summary_text(const ModelDiff& d);

}  // namespace carm::fit
