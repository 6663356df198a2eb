# carm-sim: the simulator's command line.
add_executable(carm-sim main.cpp)
target_link_libraries(carm-sim PRIVATE carm_sim carm_cli_options carm_util)
