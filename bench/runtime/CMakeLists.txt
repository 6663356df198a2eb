# Runtime benchmark: carm_eval against the Eigen reference and a lean Eigen version, in
# the same run (bench/RESULTS.md). count_instructions.sh and stack_usage.sh go with it.
#
# carm_eval and the lean Eigen version are each compiled twice, at -O2 and at -O3 (the
# option comes after the build type's flags, so it wins), so that one run gives the ratio
# at both levels. carm_eval.c's copies are renamed carm_bench_eval_o2 / _o3; they read the
# carm_model that carm_runtime's carm_load fills (same struct, same sources).
foreach(level IN ITEMS 2 3)
  add_library(carm_bench_eval_o${level} OBJECT ${PROJECT_SOURCE_DIR}/runtime/carm_eval.c)
  set_target_properties(carm_bench_eval_o${level} PROPERTIES C_STANDARD 99 C_EXTENSIONS OFF)
  target_include_directories(carm_bench_eval_o${level} PRIVATE ${PROJECT_SOURCE_DIR}/include)
  target_compile_definitions(carm_bench_eval_o${level} PRIVATE carm_eval=carm_bench_eval_o${level}
    carm__eval_sincos=carm_bench_eval_sincos_o${level})
  target_compile_options(carm_bench_eval_o${level} PRIVATE -O${level})

  add_library(carm_bench_lean_o${level} OBJECT lean_eigen.cpp)
  target_link_libraries(carm_bench_lean_o${level} PRIVATE carm_model carm_runtime)
  target_compile_features(carm_bench_lean_o${level} PRIVATE cxx_std_17)
  target_compile_definitions(carm_bench_lean_o${level} PRIVATE
    CARM_BENCH_LEAN_NS=carm_bench_lean_o${level})
  target_compile_options(carm_bench_lean_o${level} PRIVATE -O${level})
endforeach()

add_executable(carm_bench_runtime bench_runtime.cpp)
target_sources(carm_bench_runtime PRIVATE
  $<TARGET_OBJECTS:carm_bench_eval_o2> $<TARGET_OBJECTS:carm_bench_eval_o3>
  $<TARGET_OBJECTS:carm_bench_lean_o2> $<TARGET_OBJECTS:carm_bench_lean_o3>)
target_link_libraries(carm_bench_runtime PRIVATE carm_runtime carm_model carm_blob)
target_compile_features(carm_bench_runtime PRIVATE cxx_std_17)
target_compile_definitions(carm_bench_runtime PRIVATE
  CARM_BENCH_DEFAULT_BLOB="${PROJECT_SOURCE_DIR}/tests/golden/v1.0/m3_deg4.carm")

# Not a timing test: a short run proves the benchmark still builds, loads the golden blob and
# agrees with reference_eval (it exits 1 otherwise). Figures come from a manual run.
if(CARM_BUILD_TESTS)
  add_test(NAME bench_runtime_smoke COMMAND carm_bench_runtime --reps 3)
  set_tests_properties(bench_runtime_smoke PROPERTIES
    PASS_REGULAR_EXPRESSION "ratio carm_eval / lean Eigen 4x4 at -O2")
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

# carm_eval of the golden FLEX models against the golden M3, same run (bench/RESULTS.md).
add_executable(carm_bench_flex bench_flex.cpp)
target_link_libraries(carm_bench_flex PRIVATE carm_runtime)
target_compile_features(carm_bench_flex PRIVATE cxx_std_17)
target_compile_definitions(carm_bench_flex PRIVATE
  CARM_BENCH_GOLDEN_DIR="${PROJECT_SOURCE_DIR}/tests/golden")
if(CARM_BUILD_TESTS)  # builds, loads the golden blobs, every query answers; no timing verdict
  add_test(NAME bench_flex_smoke COMMAND carm_bench_flex --reps 3)
  set_tests_properties(bench_flex_smoke PROPERTIES PASS_REGULAR_EXPRESSION "ratio flex / M3")
endif()
