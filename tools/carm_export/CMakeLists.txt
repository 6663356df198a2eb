# carm-export: a model's projection matrices along a trajectory as RTK XML, a CONRAD
# projtable, CSV or JSON (docs/export.md). Evaluates with the C runtime, as carm-query does.
find_package(Eigen3 3.3 REQUIRED NO_MODULE)  # imported targets are directory-scoped
add_library(carm_export STATIC trajectory.cpp rtk_geometry.cpp export_formats.cpp)
# Users include it as "carm_export/....hpp".
target_include_directories(carm_export PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_compile_features(carm_export PUBLIC cxx_std_17)
# carm_dataset for dataset/physical_ranges.hpp, carm_util for util/option_range.hpp, Eigen for
# the nearest square-pixel camera's solve, carm_geometry for the degree constant.
target_link_libraries(carm_export PUBLIC carm::runtime PRIVATE carm_dataset carm_util
                      carm_geometry Eigen3::Eigen)

add_executable(carm-export main.cpp)
target_link_libraries(carm-export PRIVATE carm_export carm_cli_options carm_util)
