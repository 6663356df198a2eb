# The Python package `import carm` (tools/python), with pytest from the project's venv
# (CARM_VENV_PYTHON; tools/setup creates it and installs the package). Skipped, with the
# reason, where the venv or the installed package is absent.
if(CMAKE_CROSSCOMPILING OR NOT TARGET carm-query)
  return()
endif()
if(EXISTS "${CARM_VENV_PYTHON}")
  add_test(NAME python_carm
           COMMAND ${CMAKE_COMMAND} -E env CARM_QUERY=$<TARGET_FILE:carm-query>
                   CARM_GOLDEN_DIR=${PROJECT_SOURCE_DIR}/tests/golden/v1.0
                   ${CARM_VENV_PYTHON} -m pytest -q -rs -p no:cacheprovider
                   ${CMAKE_CURRENT_SOURCE_DIR})
else()
  add_test(NAME python_carm COMMAND ${CMAKE_COMMAND} -E echo
           "SKIPPED: no Python environment at ${CARM_VENV_PYTHON}: run tools/setup")
endif()
set_tests_properties(python_carm PROPERTIES LABELS python TIMEOUT 300
                     SKIP_REGULAR_EXPRESSION "SKIPPED: |carm package not installed")
