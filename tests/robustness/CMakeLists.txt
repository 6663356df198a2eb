# The generated bad-input suite (docs/robustness.md): several hundred cases across every
# tool, each checking the exit code, the message (file and field) and that every prior file
# is byte-identical. One CTest test per group so that ctest -j spreads them.
find_package(Python3 COMPONENTS Interpreter)

set(_tools carm-fit carm-detect carm-sim carm-xray-sim carm-board carm-import-projtable
           carm-query carm-check carm-diff carm-export)
set(_have_tools TRUE)
foreach(t ${_tools})
  if(NOT TARGET ${t})
    set(_have_tools FALSE)
  endif()
endforeach()

if(Python3_Interpreter_FOUND AND _have_tools)
  set(_script ${CMAKE_CURRENT_SOURCE_DIR}/bad_inputs.py)
  foreach(group fit_outputs fit_json fit_fields fit_physics fit_truth fit_cli images detect
                sim xray_sim board projtable query blob_dump check diff export)
    add_test(NAME robustness_${group}
             COMMAND Python3::Interpreter ${_script} --group ${group}
                     --bin $<TARGET_FILE_DIR:carm-fit> --work ${CMAKE_CURRENT_BINARY_DIR}/work)
    set_tests_properties(robustness_${group} PROPERTIES LABELS robustness TIMEOUT 300)
  endforeach()
  # The Done-when floor: at least 300 generated cases.
  add_test(NAME robustness_case_count COMMAND Python3::Interpreter ${_script} --list --min 300)
  set_tests_properties(robustness_case_count PROPERTIES LABELS robustness)
else()
  message(STATUS "tests/robustness: the bad-input suite needs python3 and every tool")
endif()
