# carm-check and carm-diff against the simulator's truth (tests/check/sim_model.hpp), and
# their command lines end to end (exit codes, refusals, outputs).
find_package(GTest REQUIRED)
include(GoogleTest)
find_package(Python3 COMPONENTS Interpreter)
if(TARGET carm_verify AND TARGET carm_diff_core AND TARGET carm_sim)
  add_executable(check_test check_test.cpp diff_test.cpp)
  target_link_libraries(check_test PRIVATE carm_verify carm_diff_core carm_sim carm_blob
                        carm_model GTest::gtest_main)
  gtest_discover_tests(check_test TEST_PREFIX "check." PROPERTIES LABELS check DISCOVERY_TIMEOUT 30)
endif()
if(Python3_Interpreter_FOUND AND TARGET carm-check AND TARGET carm-diff AND TARGET carm-sim
   AND TARGET carm-fit AND TARGET carm-xray-sim)
  foreach(case check_pass_warn_fail check_refusals check_from_images diff_self_and_refusals)
    add_test(NAME check_e2e_${case}
             COMMAND Python3::Interpreter ${CMAKE_CURRENT_SOURCE_DIR}/check_e2e.py ${case}
                     --bin $<TARGET_FILE_DIR:carm-check>
                     --work ${CMAKE_CURRENT_BINARY_DIR}/work)
    set_tests_properties(check_e2e_${case} PROPERTIES LABELS "check;cli" TIMEOUT 120)
  endforeach()
endif()
