# Rotations, rigid transforms, projection, rays and lattices: the lowest fitter module.
add_library(carm_geometry STATIC geometry.cpp readout.cpp)
add_library(carm::geometry ALIAS carm_geometry)
target_include_directories(carm_geometry PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_compile_features(carm_geometry PUBLIC cxx_std_17)
target_link_libraries(carm_geometry PUBLIC Eigen3::Eigen)
