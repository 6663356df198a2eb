# The dataset file format (docs/dataset-format.md): read_dataset / write_dataset.
add_library(carm_dataset STATIC dataset.cpp dataset_checks.cpp)
add_library(carm::dataset ALIAS carm_dataset)
target_include_directories(carm_dataset PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_compile_features(carm_dataset PUBLIC cxx_std_17)
target_link_libraries(carm_dataset PUBLIC Eigen3::Eigen carm_geometry carm_util PRIVATE cjson carm_json)
