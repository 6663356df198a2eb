# The block LM engine on a toy problem with known solution: values, Schur vs dense,
# covariance, fixed blocks, Huber, and the finite-difference checker itself.
find_package(GTest REQUIRED)
include(GoogleTest)
add_executable(block_lm_test block_lm_test.cpp)
target_link_libraries(block_lm_test PRIVATE carm_solve GTest::gtest_main)
gtest_discover_tests(block_lm_test)
