# The fit report as one SVG page (residual grid, LM log, axis check, CV, uncertainty, flex).
# Uses the FitResult declarations of calib/calibrate.hpp (types only, no calls), so it links
# carm_calib PUBLIC for that header's include path; the model names and the flex basis
# (term names, evaluation) come from carm_model.
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
add_library(carm_plot STATIC fit_report_svg.cpp flex_section.cpp flex_terms.cpp)
add_library(carm::plot ALIAS carm_plot)
target_include_directories(carm_plot PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_compile_features(carm_plot PUBLIC cxx_std_17)
target_link_libraries(carm_plot PUBLIC carm_calib carm_model Eigen3::Eigen)
