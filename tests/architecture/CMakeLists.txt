# The layering the build enforces (issue 13): the CMakeLists against the sources' includes.
# Plain python3 (no venv): the check reads files only, so it runs once, in the host build;
# the cross sub-builds (tests/targets) would start it through their emulator.
if(CMAKE_CROSSCOMPILING)
  return()
endif()
find_package(Python3 COMPONENTS Interpreter)
if(Python3_Interpreter_FOUND)
  add_test(NAME architecture_layering
           COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/layering_test.py
                   ${PROJECT_SOURCE_DIR})
  # The check itself must fail: broken copies of the tree (a dropped link, a dead link, an
  # include from a lower layer) each give their violation.
  add_test(NAME architecture_layering_catches
           COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/layering_catches_test.py
                   ${PROJECT_SOURCE_DIR})
  # Tests where docs/architecture.md says: tests/<module> per fitter module, files X_test.
  add_test(NAME architecture_test_folders
           COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/placement_test.py
                   ${PROJECT_SOURCE_DIR})
  add_test(NAME architecture_test_folders_catches
           COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/placement_catches_test.py
                   ${PROJECT_SOURCE_DIR})
else()
  message(STATUS "tests/architecture: python3 not found, the layering check is not registered")
endif()
