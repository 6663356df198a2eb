# The fit report as one SVG page (residual grid, LM log, axis check, CV, uncertainty).
# Depends on the standard library and the FitResult declarations only (carm_calib's header,
# which includes Eigen's headers) and carm_model's names; no link dependency on the
# fitting engine.
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
add_library(carm_plot STATIC fit_report_svg.cpp)
add_library(carm::plot ALIAS carm_plot)
target_include_directories(carm_plot PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_compile_features(carm_plot PUBLIC cxx_std_17)
target_link_libraries(carm_plot PUBLIC Eigen3::Eigen PRIVATE carm_model)
