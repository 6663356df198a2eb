# Benchmarks: each prints its figures as ratios against a baseline run beside it.
add_subdirectory(runtime)  # carm_eval vs Eigen, instructions, stack, sizeof(carm_model)
add_subdirectory(fit)      # carm-fit end to end: speed vs OpenCV, accuracy vs truth
add_subdirectory(solver)   # block LM vs Eigen dense LM vs cv::LMSolver on the M1 problem
add_subdirectory(detect)   # crossing detection: speed vs findChessboardCorners, accuracy vs truth
add_subdirectory(check)    # carm-check: resolution of a 3-view check vs its noise floor
