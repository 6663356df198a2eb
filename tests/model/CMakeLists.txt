# fitter/model: reference_eval against docs/blob-format.md section 5 written out in the test.
find_package(GTest REQUIRED)
include(GoogleTest)
add_executable(model_test model_test.cpp)
target_link_libraries(model_test PRIVATE carm_model GTest::gtest_main)
gtest_discover_tests(model_test DISCOVERY_TIMEOUT 30)
