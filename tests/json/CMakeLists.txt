# check_strict_json (fitter/json): strict RFC 8259, paths in messages, limits, blanked spans.
# The CTest names were "dataset.JsonStrict.*" while the file sat in tests/dataset; the prefix
# now names the module under test.
find_package(GTest REQUIRED)
include(GoogleTest)
add_executable(json_strict_test json_strict_test.cpp)
target_link_libraries(json_strict_test PRIVATE carm_json GTest::gtest_main)
gtest_discover_tests(json_strict_test TEST_PREFIX "json." DISCOVERY_TIMEOUT 30)
