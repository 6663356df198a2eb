# calibrate(): the models M1, M2, M3, Dumay and per-view on the block LM engine, with
# robust rejection, identifiability, cross-validation, covariance and the axis check.
add_library(carm_calib STATIC chain_problem.cpp fit_tools.cpp fit_run.cpp fit_baselines.cpp flex_fit.cpp calibrate.cpp
            residual_figures.cpp rejection_pattern.cpp parameter_table.cpp axis_check.cpp projection_uncertainty.cpp
            model_build.cpp)
add_library(carm::calib ALIAS carm_calib)
target_include_directories(carm_calib PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_compile_features(carm_calib PUBLIC cxx_std_17)
target_link_libraries(carm_calib PUBLIC carm_model carm_dataset carm_solve Eigen3::Eigen
                      PRIVATE carm_init carm_blob)
