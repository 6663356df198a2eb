add_executable(carm-board main.cpp)
target_link_libraries(carm-board PRIVATE carm_board carm_util)
