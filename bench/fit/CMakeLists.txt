# End-to-end figures of the fitter: speed against OpenCV's calibrateCamera on the same
# points, and the error against truth of every model (bench/RESULTS.md, "Fit").
find_package(OpenCV REQUIRED COMPONENTS core calib3d)
add_executable(carm-bench-fit bench_fit.cpp)
target_link_libraries(carm-bench-fit PRIVATE carm_calib carm_sim carm_truth carm_model
                      ${OpenCV_LIBS})
target_include_directories(carm-bench-fit PRIVATE ${OpenCV_INCLUDE_DIRS})
