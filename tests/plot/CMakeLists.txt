# The fit report: the SVG's cells, curves, omitted sections and escaping on hand-built results
# (the paper's Table 1), XML well-formedness of written files checked by Python's parser, and
# the JSON's fields.
include(GoogleTest)
add_library(carm_plot_samples STATIC plot_samples.cpp)
target_link_libraries(carm_plot_samples PUBLIC carm_plot)

add_executable(fit_report_svg_test fit_report_svg_test.cpp)
target_link_libraries(fit_report_svg_test PRIVATE carm_plot_samples GTest::gtest_main)
gtest_discover_tests(fit_report_svg_test)
add_executable(flex_section_svg_test flex_section_svg_test.cpp)
target_link_libraries(flex_section_svg_test PRIVATE carm_plot_samples GTest::gtest_main)
gtest_discover_tests(flex_section_svg_test)

add_executable(fit_report_json_test fit_report_json_test.cpp)
target_link_libraries(fit_report_json_test PRIVATE carm_plot cjson GTest::gtest_main)
gtest_discover_tests(fit_report_json_test)

add_executable(write_plot_samples write_plot_samples.cpp)
target_link_libraries(write_plot_samples PRIVATE carm_plot_samples)
set(_plot_dir ${CMAKE_CURRENT_BINARY_DIR}/samples)
file(MAKE_DIRECTORY ${_plot_dir})
add_test(NAME plot_write_samples COMMAND write_plot_samples ${_plot_dir})
set_tests_properties(plot_write_samples PROPERTIES FIXTURES_SETUP plot_svg_files)
find_package(Python3 COMPONENTS Interpreter)
if(Python3_FOUND)
  add_test(NAME plot_svg_well_formed
           COMMAND Python3::Interpreter ${CMAKE_CURRENT_SOURCE_DIR}/check_svg.py
                   ${_plot_dir}/full.svg ${_plot_dir}/m1.svg ${_plot_dir}/empty.svg
                   ${_plot_dir}/flex.svg ${_plot_dir}/flex_kept.svg)
  set_tests_properties(plot_svg_well_formed PROPERTIES FIXTURES_REQUIRED plot_svg_files)
else()
  message(STATUS "python3 not found: plot_svg_well_formed is not registered")
endif()
