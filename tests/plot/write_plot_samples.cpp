// Writes sample reports for the XML well-formedness test (check_svg.py) and for looking at
// them: full.svg (M2, every section), m1.svg (no cross-validation), empty.svg (nothing),
// flex.svg (the flex section) and flex_kept.svg (flex tried, the rigid model kept).
#include "plot/fit_report_svg.hpp"
#include "plot_samples.hpp"

#include <fstream>
#include <iostream>

int main(int argc, char** argv) {
  if (argc != 2) {
    std::cerr << "usage: write_plot_samples OUTPUT_DIR\n";
    return 2;
  }
  using namespace carm::fit;
  const std::string dir = argv[1];
  const struct {
    const char* name;
    FitResult fit;
    const char* title;
  } samples[] = {
      {"full.svg", test::sample_fit(), "Table 1 grid <M2> & \"friends\" \xff"},
      {"m1.svg", test::sample_fit_m1(), "M1, no cross-validation"},
      {"empty.svg", FitResult{}, "an empty fit result"},
      {"flex.svg", test::sample_fit_flex(), "flex, gravity order 1 chosen"},
      {"flex_kept.svg", test::sample_fit_flex_rejected(), "flex tried, m2 kept"},
  };
  for (const auto& s : samples) {
    const std::string path = dir + "/" + s.name;
    std::ofstream out(path, std::ios::binary);
    out << fit_report_svg(s.fit, s.title);
    if (!out.flush()) {
      std::cerr << "write_plot_samples: cannot write " << path << "\n";
      return 1;
    }
  }
  return 0;
}
