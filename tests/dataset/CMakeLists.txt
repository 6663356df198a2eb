# read_dataset / write_dataset: error messages, warnings, exact round trip.
find_package(GTest REQUIRED)
find_package(cJSON REQUIRED)
include(GoogleTest)
add_executable(dataset_test dataset_test.cpp)
target_link_libraries(dataset_test PRIVATE carm_dataset carm_sim carm_util cjson GTest::gtest_main)
gtest_discover_tests(dataset_test TEST_PREFIX "dataset." DISCOVERY_TIMEOUT 30)
