# The simulator of non-ideal C-arms with known truth (library; the CLI is tools/carm_sim).
# Imported targets are directory-scoped: find them here too, not only in fitter/.
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(cJSON REQUIRED)
add_library(carm_sim STATIC sim.cpp gravity_flex.cpp)
add_library(carm::sim ALIAS carm_sim)
# Users include it as "sim/sim.hpp".
target_include_directories(carm_sim PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_compile_features(carm_sim PUBLIC cxx_std_17)
target_link_libraries(carm_sim PUBLIC carm_model carm_dataset Eigen3::Eigen PRIVATE cjson carm_util carm_truth)
