# carm-query: evaluate a .carm model from the command line (C99, on the double runtime).
include(GNUInstallDirs)
add_executable(carm-query carm_query.c)
set_target_properties(carm-query PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON C_EXTENSIONS OFF)
target_compile_options(carm-query PRIVATE
  $<$<C_COMPILER_ID:GNU,Clang,AppleClang>:-pedantic -Wall -Wextra -Werror>)
target_link_libraries(carm-query PRIVATE carm::runtime)
install(TARGETS carm-query RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
