# calibrate() and its residual model: finite-difference gradient checks, values against
# the reference chain, and the acceptance figures against the simulator's truth.
find_package(GTest REQUIRED)
include(GoogleTest)
add_executable(test_chain_jacobian test_chain_jacobian.cpp)
target_link_libraries(test_chain_jacobian PRIVATE carm_calib GTest::gtest_main)
gtest_discover_tests(test_chain_jacobian)

add_executable(test_calibrate test_calibrate.cpp)
target_link_libraries(test_calibrate PRIVATE carm_calib carm_sim carm_truth GTest::gtest_main)
gtest_discover_tests(test_calibrate PROPERTIES TIMEOUT 120)

add_executable(test_input_checks test_input_checks.cpp)
target_link_libraries(test_input_checks PRIVATE carm_calib carm_sim GTest::gtest_main)
gtest_discover_tests(test_input_checks PROPERTIES TIMEOUT 120)

add_executable(test_uncertainty test_uncertainty.cpp)
target_link_libraries(test_uncertainty PRIVATE carm_calib carm_sim carm_truth GTest::gtest_main)
gtest_discover_tests(test_uncertainty PROPERTIES TIMEOUT 300)

add_executable(test_flex test_flex.cpp)
target_link_libraries(test_flex PRIVATE carm_calib carm_sim carm_truth GTest::gtest_main)
gtest_discover_tests(test_flex PROPERTIES TIMEOUT 300)

add_executable(test_rejection_pattern test_rejection_pattern.cpp)
target_link_libraries(test_rejection_pattern PRIVATE carm_calib GTest::gtest_main)
gtest_discover_tests(test_rejection_pattern)
