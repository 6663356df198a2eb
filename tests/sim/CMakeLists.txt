# The simulator against independent truth: reference_eval, geometry, statistics, (31).
find_package(GTest REQUIRED)
find_package(cJSON REQUIRED)
include(GoogleTest)
add_executable(sim_test sim_test.cpp)
target_link_libraries(sim_test PRIVATE carm_sim carm_dataset carm_model cjson GTest::gtest_main)
target_compile_definitions(sim_test PRIVATE CARM_SIM_EXE="$<TARGET_FILE:carm-sim>")
add_dependencies(sim_test carm-sim)
gtest_discover_tests(sim_test TEST_PREFIX "sim." DISCOVERY_TIMEOUT 30)
