# fitter/util on its own: SHA-256, hex, UTF-8, and the output set every tool writes through.
find_package(GTest REQUIRED)
include(GoogleTest)
add_executable(util_test util_test.cpp output_set_test.cpp)
target_link_libraries(util_test PRIVATE carm_util GTest::gtest_main)
gtest_discover_tests(util_test PROPERTIES LABELS cli)
# sha256 of a real file from ../shared, against sha256sum (skipped when the folder is absent)
target_compile_definitions(util_test PRIVATE CARM_SHARED_DIR="${CARM_SHARED_DIR}")
