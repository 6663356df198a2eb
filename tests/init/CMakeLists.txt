# initialize() and estimate_focal_law() against known truth: the in-test generator
# (synth.cpp) always, the simulator (tools/sim, carm_sim) when it is part of the build.
find_package(GTest REQUIRED)
include(GoogleTest)
set(init_test_sources init_test.cpp init_degenerate_test.cpp focal_law_test.cpp readout_checks_test.cpp
                      synth.cpp)
if(TARGET carm_sim)
  list(APPEND init_test_sources init_sim_test.cpp)
endif()
add_executable(init_test ${init_test_sources})
target_link_libraries(init_test PRIVATE carm_init carm_model GTest::gtest_main)
if(TARGET carm_sim)
  target_link_libraries(init_test PRIVATE carm_sim)
endif()
gtest_discover_tests(init_test DISCOVERY_TIMEOUT 30)
