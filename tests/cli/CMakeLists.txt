# carm-fit: unit tests of its parts (arguments, dataset input) and end-to-end runs
# carm-sim -> carm-fit -> carm-query against the simulator's truth.
find_package(GTest REQUIRED)
find_package(Python3 COMPONENTS Interpreter)

if(TARGET carm_fit_cli AND TARGET carm_sim)
  add_executable(carm_fit_unit_test carm_fit_unit_test.cpp)
  target_link_libraries(carm_fit_unit_test PRIVATE carm_fit_cli carm_sim GTest::gtest_main)
  gtest_discover_tests(carm_fit_unit_test PROPERTIES LABELS cli)
  # carm-sim --flex with a 3-D lattice for the flex end-to-end test (carm-sim has no phantom option).
  add_executable(flex_phantom_sim flex_phantom_sim.cpp)
  target_link_libraries(flex_phantom_sim PRIVATE carm_sim)
endif()

if(Python3_Interpreter_FOUND AND TARGET carm-fit AND TARGET carm-sim AND TARGET carm-query)
  foreach(case usage m1_truth auto_m3 bad_missing bad_json bad_point_id bad_truth
               fit_failure_keeps_old)
    add_test(NAME cli_e2e_${case}
             COMMAND Python3::Interpreter ${CMAKE_CURRENT_SOURCE_DIR}/cli_e2e.py ${case}
                     --bin $<TARGET_FILE_DIR:carm-fit>
                     --work ${CMAKE_CURRENT_BINARY_DIR}/work)
    set_tests_properties(cli_e2e_${case} PROPERTIES LABELS cli TIMEOUT 60)
  endforeach()
  # The flex model on a bending C-arm seen through a 3-D lattice, then the users' tools on it.
  if(TARGET flex_phantom_sim AND TARGET carm-check AND TARGET carm-diff AND TARGET carm-export)
    add_test(NAME cli_e2e_flex_phantom
             COMMAND Python3::Interpreter ${CMAKE_CURRENT_SOURCE_DIR}/cli_e2e.py flex_phantom
                     --bin $<TARGET_FILE_DIR:carm-fit> --work ${CMAKE_CURRENT_BINARY_DIR}/work)
    set_tests_properties(cli_e2e_flex_phantom PROPERTIES LABELS cli TIMEOUT 120)
  endif()
  if(TARGET carm-xray-sim)  # image input: render (PNG, DICOM), detect, fit
    foreach(case images_m1 images_bad dicom_m1 dicom_monochrome1 dicom_missing_angle)
      add_test(NAME cli_e2e_${case}
               COMMAND Python3::Interpreter ${CMAKE_CURRENT_SOURCE_DIR}/cli_e2e.py ${case}
                       --bin $<TARGET_FILE_DIR:carm-fit>
                       --work ${CMAKE_CURRENT_BINARY_DIR}/work)
      set_tests_properties(cli_e2e_${case} PROPERTIES LABELS cli TIMEOUT 180)
    endforeach()
  endif()
else()
  message(STATUS "tests/cli: end-to-end tests need python3, carm-fit, carm-sim and carm-query")
endif()

# Outputs of every tool (docs/usage.md, "Outputs"): refused output paths change nothing;
# under strace's fault injection a signal or an error at each rename and fsync leaves the
# old set or the new set. The strace cases are skipped (exit 77) without strace.
if(Python3_Interpreter_FOUND AND TARGET carm-fit AND TARGET carm-sim AND TARGET carm-detect
   AND TARGET carm-board AND TARGET carm-xray-sim)
  foreach(case fit_refused fit_folder_output detect_refused board_refused sim_refused fit_lock
               fit_signal_each_rename fit_signal_each_fsync fit_error_each_rename
               fit_error_each_fsync fit_interrupt_during_fit fit_concurrent sim_together
               sim_stale_holdout)
    add_test(NAME outputs_${case}
             COMMAND Python3::Interpreter ${CMAKE_CURRENT_SOURCE_DIR}/outputs_e2e.py ${case}
                     --bin $<TARGET_FILE_DIR:carm-fit>
                     --work ${CMAKE_CURRENT_BINARY_DIR}/outputs_work)
    set_tests_properties(outputs_${case} PROPERTIES LABELS cli TIMEOUT 120 SKIP_RETURN_CODE 77)
  endforeach()
endif()
