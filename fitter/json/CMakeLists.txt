# Strict JSON (RFC 8259) for every input file: check_strict_json names the field of any
# fault; then cJSON parses the checked text (json_strict.hpp).
add_library(carm_json STATIC json_strict.cpp)
add_library(carm::json ALIAS carm_json)
target_include_directories(carm_json PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_compile_features(carm_json PUBLIC cxx_std_17)
target_link_libraries(carm_json PUBLIC cjson carm_util)
