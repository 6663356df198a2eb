# End-to-end figures of the fitter: speed against OpenCV's calibrateCamera on the same
# points, and the error against truth of every model (bench/RESULTS.md, "Fit").
find_package(OpenCV REQUIRED COMPONENTS core calib3d)
add_executable(carm-bench-fit bench_fit.cpp)
target_link_libraries(carm-bench-fit PRIVATE carm_calib carm_sim carm_truth carm_model
                      ${OpenCV_LIBS})
target_include_directories(carm-bench-fit PRIVATE ${OpenCV_INCLUDE_DIRS})
# Images to model on every core (issue 14): --jobs 1 against the default, baselines one
# after the other against concurrently. Not a test: `cmake --build build --target bench_pipeline`.
find_package(Python3 COMPONENTS Interpreter)
# CARM_SCIPY_PYTHON: an interpreter with numpy and scipy adds the scipy M1 refinement
# (bench/fit/scipy_m1.py) and the ratios to it; empty, it is skipped.
set(CARM_SCIPY_PYTHON "" CACHE FILEPATH "a Python with numpy and scipy for bench_pipeline's scipy baseline")
add_custom_target(bench_pipeline
  COMMAND Python3::Interpreter ${CMAKE_CURRENT_SOURCE_DIR}/pipeline.py
          --bin $<TARGET_FILE_DIR:carm-fit> --work ${CMAKE_BINARY_DIR}/bench_pipeline
          $<$<BOOL:${CARM_SCIPY_PYTHON}>:--scipy-python=${CARM_SCIPY_PYTHON}>
  DEPENDS carm-fit carm-detect carm-xray-sim
  USES_TERMINAL
  COMMENT "bench/fit/pipeline.py: images to model, --jobs 1 vs the default")
# Every method on CONRAD's real gantry in one run (issue 8, docs/realdata.md): M2, per-view,
# lookup tables of cameras, the true matrices' jitter, flex. Not a test:
# `cmake --build build --target bench_realdata_flex` (or run carm-bench-realdata-flex --quick).
add_executable(carm-bench-realdata-flex realdata_flex.cpp)
target_link_libraries(carm-bench-realdata-flex PRIVATE carm_calib carm_truth carm_model
                      carm_dataset carm_projtable carm_projtable_baselines)
target_compile_definitions(carm-bench-realdata-flex PRIVATE
  CARM_DEFAULT_PROJTABLE="${CARM_SHARED_DIR}/data/conrad-artis-projtable/projTable.txt")
add_custom_target(bench_realdata_flex
  COMMAND carm-bench-realdata-flex
  DEPENDS carm-bench-realdata-flex
  USES_TERMINAL
  COMMENT "bench/fit/realdata_flex.cpp: every method on the real gantry (docs/realdata.md)")
# Flex on the simulator's bending gantry against the rigid models (issue 8's synthetic
# targets). Not a test: `cmake --build build --target bench_flex_sim`.
add_executable(carm-bench-flex-sim flex_sim.cpp)
target_link_libraries(carm-bench-flex-sim PRIVATE carm_calib carm_sim carm_truth carm_model)
add_custom_target(bench_flex_sim
  COMMAND carm-bench-flex-sim
  DEPENDS carm-bench-flex-sim
  USES_TERMINAL
  COMMENT "bench/fit/flex_sim.cpp: flex on the bending gantry (bench/RESULTS.md)")
