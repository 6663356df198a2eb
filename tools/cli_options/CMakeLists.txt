# Header-only option helpers shared by the tools' command lines (cli_options.hpp).
add_library(carm_cli_options INTERFACE)
target_include_directories(carm_cli_options INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_compile_features(carm_cli_options INTERFACE cxx_std_17)
