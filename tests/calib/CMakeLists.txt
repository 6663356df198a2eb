# calibrate() and its residual model: finite-difference gradient checks, values against
# the reference chain, and the acceptance figures against the simulator's truth.
find_package(GTest REQUIRED)
include(GoogleTest)
add_executable(chain_jacobian_test chain_jacobian_test.cpp)
target_link_libraries(chain_jacobian_test PRIVATE carm_calib GTest::gtest_main)
gtest_discover_tests(chain_jacobian_test)

add_executable(calibrate_test calibrate_test.cpp)
target_link_libraries(calibrate_test PRIVATE carm_calib carm_sim carm_truth GTest::gtest_main)
gtest_discover_tests(calibrate_test PROPERTIES TIMEOUT 120)

add_executable(input_checks_test input_checks_test.cpp)
target_link_libraries(input_checks_test PRIVATE carm_calib carm_sim GTest::gtest_main)
gtest_discover_tests(input_checks_test PROPERTIES TIMEOUT 120)

add_executable(uncertainty_test uncertainty_test.cpp)
target_link_libraries(uncertainty_test PRIVATE carm_calib carm_sim carm_truth GTest::gtest_main)
gtest_discover_tests(uncertainty_test PROPERTIES TIMEOUT 300)

add_executable(flex_test flex_test.cpp)
target_link_libraries(flex_test PRIVATE carm_calib carm_sim carm_truth GTest::gtest_main)
gtest_discover_tests(flex_test PROPERTIES TIMEOUT 300)

add_executable(rejection_pattern_test rejection_pattern_test.cpp)
target_link_libraries(rejection_pattern_test PRIVATE carm_calib GTest::gtest_main)
gtest_discover_tests(rejection_pattern_test)

add_executable(baselines_test baselines_test.cpp)
target_link_libraries(baselines_test PRIVATE carm_calib carm_sim carm_truth GTest::gtest_main)
gtest_discover_tests(baselines_test PROPERTIES TIMEOUT 300)
add_executable(readout_test readout_test.cpp)
target_link_libraries(readout_test PRIVATE carm_calib carm_sim carm_truth GTest::gtest_main)
gtest_discover_tests(readout_test PROPERTIES TIMEOUT 300)
