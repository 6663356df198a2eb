# The generic block-sparse Levenberg-Marquardt engine (Schur complement on local blocks).
add_library(carm_solve STATIC block_lm.cpp)
add_library(carm::solve ALIAS carm_solve)
target_include_directories(carm_solve PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_compile_features(carm_solve PUBLIC cxx_std_17)
target_link_libraries(carm_solve PUBLIC Eigen3::Eigen)
