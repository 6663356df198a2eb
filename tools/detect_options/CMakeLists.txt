# The detection options shared by carm-detect and carm-fit (detect_options.hpp).
add_library(carm_detect_options STATIC detect_options.cpp)
target_include_directories(carm_detect_options PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_link_libraries(carm_detect_options PUBLIC carm_detect)
