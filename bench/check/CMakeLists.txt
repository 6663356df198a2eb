# carm-check's sensitivity: how far a model error moves the check's figure from 3 views,
# against the noise floor measured in the same run (the check of the exact model).
if(TARGET carm_verify AND TARGET carm_sim)
  add_executable(bench_check_sensitivity check_sensitivity.cpp)
  target_include_directories(bench_check_sensitivity PRIVATE ${PROJECT_SOURCE_DIR}/tests/check)
  target_link_libraries(bench_check_sensitivity PRIVATE carm_verify carm_sim carm_blob carm_model)
endif()
