# read_dataset / write_dataset: error messages, warnings, exact round trip.
find_package(GTest REQUIRED)
find_package(cJSON REQUIRED)
include(GoogleTest)
add_executable(dataset_test dataset_test.cpp)
target_link_libraries(dataset_test PRIVATE carm_dataset carm_sim carm_util cjson GTest::gtest_main)
gtest_discover_tests(dataset_test TEST_PREFIX "dataset." DISCOVERY_TIMEOUT 30)

# check_dataset_physics and the blob's limits, checked when the dataset is read.
add_executable(dataset_checks_test dataset_checks_test.cpp)
target_link_libraries(dataset_checks_test PRIVATE carm_dataset cjson GTest::gtest_main)
gtest_discover_tests(dataset_checks_test TEST_PREFIX "dataset." DISCOVERY_TIMEOUT 30)

# The reader's limits: strict JSON by field, file and string sizes, and its peak memory,
# measured on dataset_read_probe (read_dataset, and carm-fit's one-pass read).
add_executable(dataset_read_probe dataset_read_probe.cpp)
target_link_libraries(dataset_read_probe PRIVATE carm_fit_cli carm_dataset)
add_executable(dataset_limits_test dataset_limits_test.cpp)
target_link_libraries(dataset_limits_test PRIVATE carm_dataset cjson GTest::gtest_main)
target_compile_definitions(dataset_limits_test PRIVATE
                           DATASET_READ_PROBE="$<TARGET_FILE:dataset_read_probe>")
add_dependencies(dataset_limits_test dataset_read_probe)
gtest_discover_tests(dataset_limits_test TEST_PREFIX "dataset." DISCOVERY_TIMEOUT 30)
