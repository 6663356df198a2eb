# The block LM engine on a toy problem with known solution: values, Schur vs dense,
# covariance, fixed blocks, Huber, and the finite-difference checker itself.
find_package(GTest REQUIRED)
include(GoogleTest)
add_executable(test_block_lm test_block_lm.cpp)
target_link_libraries(test_block_lm PRIVATE carm_solve GTest::gtest_main)
gtest_discover_tests(test_block_lm)
