# carm::fit as a user takes it (fitter/package): install carm to a temporary prefix, check
# the installed headers, then configure, build and run a separate CMake project that finds
# it with find_package(carm COMPONENTS fit), calibrates a simulated dataset and loads the
# blob it writes with the installed runtime (run_fit_consumer.cmake).
if(CMAKE_CROSSCOMPILING)
  return()
endif()
find_package(Python3 COMPONENTS Interpreter)
if(NOT Python3_Interpreter_FOUND)
  message(STATUS "tests/package: python3 not found, the installed-library tests are not registered")
  return()
endif()
add_test(NAME fit_package_consumer
         COMMAND ${CMAKE_COMMAND} -DSRC=${PROJECT_SOURCE_DIR} -DBUILD=${CMAKE_BINARY_DIR}
                 -DWORK=${CMAKE_CURRENT_BINARY_DIR}/consumer_work
                 -DCARM_SIM=$<TARGET_FILE:carm-sim> -DPYTHON=${Python3_EXECUTABLE}
                 "-DGENERATOR=${CMAKE_GENERATOR}" -DCXX=${CMAKE_CXX_COMPILER}
                 -DC=${CMAKE_C_COMPILER}
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/run_fit_consumer.cmake)
# Installs the whole build: every target must be built first (ctest after a full build).
set_tests_properties(fit_package_consumer PROPERTIES LABELS "package" TIMEOUT 600
                     RESOURCE_LOCK carm_install)  # with carm_runtime_consumer_package
# The header check must fail on a header that includes outside the installed tree.
add_test(NAME fit_package_header_check_catches
         COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/check_installed_headers.py
                 --self-test)
set_tests_properties(fit_package_header_check_catches PROPERTIES LABELS "package")
