# The truth file, its reader and its writer, and the error of a fitted model against it
# (tests, carm-fit --truth, bench/fit).
add_library(carm_truth STATIC truth.cpp truth_match.cpp truth_write.cpp)
add_library(carm::truth ALIAS carm_truth)
target_include_directories(carm_truth PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_compile_features(carm_truth PUBLIC cxx_std_17)
target_link_libraries(carm_truth PUBLIC carm_model carm_dataset PRIVATE cjson carm_json)
