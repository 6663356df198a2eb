# Initial values from the data (Zhang, (10)-(21)) and the plate-series focal law (28)-(31).
add_library(carm_init STATIC initialize.cpp focal_law.cpp zhang.cpp input_checks.cpp readout_checks.cpp)
add_library(carm::init ALIAS carm_init)
target_include_directories(carm_init PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_compile_features(carm_init PUBLIC cxx_std_17)
target_link_libraries(carm_init PUBLIC carm_model carm_dataset Eigen3::Eigen
                      PRIVATE opencv_core opencv_calib3d NLopt::nlopt)
