# carm_projtable: a real C-arm's geometry (CONRAD projTable) as a dataset + truth, and its CLI.
find_package(cJSON REQUIRED)  # imported targets are directory-scoped
add_library(carm_projtable STATIC projtable.cpp)
add_library(carm::projtable ALIAS carm_projtable)
# Users include it as "import_projtable/projtable.hpp".
target_include_directories(carm_projtable PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_compile_features(carm_projtable PUBLIC cxx_std_17)
target_link_libraries(carm_projtable PUBLIC carm_model carm_dataset PRIVATE carm_sim carm_truth cjson)

add_executable(carm-import-projtable main.cpp)
target_link_libraries(carm-import-projtable PRIVATE carm_projtable carm_util)

# The baselines of the real-gantry benchmark (bench/fit/realdata_flex.cpp): general 3x4
# cameras from a 3-D phantom (DLT + LM) and a table of cameras interpolated in alpha.
add_library(carm_projtable_baselines STATIC camera_dlt.cpp camera_lut.cpp)
target_include_directories(carm_projtable_baselines PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_compile_features(carm_projtable_baselines PUBLIC cxx_std_17)
target_link_libraries(carm_projtable_baselines PUBLIC carm_geometry carm_model carm_truth)
