# The error of a fitted model against a simulated C-arm's truth (tests, carm-fit --truth,
# bench/fit).
add_library(carm_truth STATIC truth.cpp truth_match.cpp)
add_library(carm::truth ALIAS carm_truth)
target_include_directories(carm_truth PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_compile_features(carm_truth PUBLIC cxx_std_17)
target_link_libraries(carm_truth PUBLIC carm_model carm_dataset PRIVATE cjson carm_json)
