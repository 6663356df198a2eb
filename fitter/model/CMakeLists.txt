# The model as the fitter holds it, and the Eigen reference evaluation.
add_library(carm_model STATIC model.cpp)
add_library(carm::model ALIAS carm_model)
target_include_directories(carm_model PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_compile_features(carm_model PUBLIC cxx_std_17)
target_link_libraries(carm_model PUBLIC carm_geometry Eigen3::Eigen)
