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
add_custom_target(bench_pipeline
  COMMAND Python3::Interpreter ${CMAKE_CURRENT_SOURCE_DIR}/pipeline.py
          --bin $<TARGET_FILE_DIR:carm-fit> --work ${CMAKE_BINARY_DIR}/bench_pipeline
  DEPENDS carm-fit carm-detect carm-xray-sim
  USES_TERMINAL
  COMMENT "bench/fit/pipeline.py: images to model, --jobs 1 vs the default")
