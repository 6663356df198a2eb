# Block LM (fitter/solve) vs Eigen's dense LevenbergMarquardt vs OpenCV's cv::LMSolver on
# the same M1 problem (same data, same start): time, iterations, final cost.
find_package(OpenCV REQUIRED COMPONENTS core calib3d)
add_executable(bench_solver bench_solver.cpp)
target_link_libraries(bench_solver PRIVATE carm_calib carm_init carm_sim carm_truth opencv_core opencv_calib3d)
