# carm-diff: where two models disagree. The comparison and its report are a library so
# tests/check can test them; the model file and the rigid alignment are carm_verify's.
add_library(carm_diff_core STATIC model_diff.cpp diff_report.cpp)
target_include_directories(carm_diff_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(carm_diff_core PUBLIC carm_verify PRIVATE carm_truth carm_plot carm_util cjson)

add_executable(carm-diff main.cpp)
target_link_libraries(carm-diff PRIVATE carm_diff_core carm_cli_options carm_util)
