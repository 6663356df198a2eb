# Runtime benchmark: carm_eval against the Eigen reference and a lean Eigen version, in
# the same run (bench/RESULTS.md). count_instructions.sh and stack_usage.sh go with it.
add_executable(carm_bench_runtime bench_runtime.cpp)
target_link_libraries(carm_bench_runtime PRIVATE carm_runtime carm_model carm_blob)
target_compile_features(carm_bench_runtime PRIVATE cxx_std_17)
target_compile_definitions(carm_bench_runtime PRIVATE
  CARM_BENCH_DEFAULT_BLOB="${PROJECT_SOURCE_DIR}/tests/golden/v1.0/m3_deg4.carm")

# Not a timing test: a short run proves the benchmark still builds, loads the golden blob and
# agrees with reference_eval (it exits 1 otherwise). Figures come from a manual run.
if(CARM_BUILD_TESTS)
  add_test(NAME bench_runtime_smoke COMMAND carm_bench_runtime --reps 3)
  set_tests_properties(bench_runtime_smoke PROPERTIES
    PASS_REGULAR_EXPRESSION "ratio carm_eval / reference_eval")
endif()

# The C baseline of the Python batch bench (bench/python/bench_eval.py; bench/RESULTS.md).
add_executable(carm_bench_eval_loop bench_eval_loop.c)
target_link_libraries(carm_bench_eval_loop PRIVATE carm_runtime)
set_target_properties(carm_bench_eval_loop PROPERTIES C_STANDARD 99 C_EXTENSIONS OFF)
if(CARM_BUILD_TESTS AND EXISTS "${CARM_VENV_PYTHON}")
  # not a timing test: a small run proves the bench and its check still work
  add_test(NAME bench_python_eval_smoke
           COMMAND ${CARM_VENV_PYTHON} ${PROJECT_SOURCE_DIR}/bench/python/bench_eval.py
                   --n 2000 --reps 1 --loop $<TARGET_FILE:carm_bench_eval_loop>)
  set_tests_properties(bench_python_eval_smoke PROPERTIES
    PASS_REGULAR_EXPRESSION "ratio python / c_loop" SKIP_REGULAR_EXPRESSION "SKIPPED:")
endif()
