# fitter/truth: the error metric, the truth file's reader (on the simulator's files and broken
# ones) and its writer (round trips through the reader, closing members, refusals).
find_package(GTest REQUIRED)
find_package(cJSON REQUIRED)
include(GoogleTest)
add_executable(truth_test truth_test.cpp truth_write_test.cpp)
target_link_libraries(truth_test PRIVATE carm_truth carm_sim cjson GTest::gtest_main)
gtest_discover_tests(truth_test TEST_PREFIX "truth." DISCOVERY_TIMEOUT 30)
