# fitter/geometry on its own.
find_package(GTest REQUIRED)
include(GoogleTest)
add_executable(geometry_test geometry_test.cpp)
target_link_libraries(geometry_test PRIVATE carm_geometry GTest::gtest_main)
gtest_discover_tests(geometry_test)
