# The fit report, both its files: MODEL.report.json (fit_report_json) and MODEL.report.svg, one
# SVG page (residual grid, LM log, axis check, CV, uncertainty, flex); and the SVG primitives
# carm-check's and carm-diff's pages share (svg_page.hpp). Uses the FitResult declarations
# of calib/calibrate.hpp (types only, no calls), so it links carm_calib PUBLIC for that
# header's include path; the error against truth (TruthSummary) comes from carm_truth, the
# model names and the flex basis (term names, evaluation) from carm_model.
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
add_library(carm_plot STATIC fit_report_json.cpp fit_report_svg.cpp flex_section.cpp flex_terms.cpp)
add_library(carm::plot ALIAS carm_plot)
target_include_directories(carm_plot PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_compile_features(carm_plot PUBLIC cxx_std_17)
target_link_libraries(carm_plot PUBLIC carm_calib carm_model carm_truth Eigen3::Eigen
                      PRIVATE carm_util cjson)
