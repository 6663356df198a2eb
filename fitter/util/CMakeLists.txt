# Small helpers shared by the fitter and the tools: SHA-256, hex, UTF-8, atomic file writes and
# output sets.
add_library(carm_util STATIC sha256.cpp file_io.cpp output_set.cpp hex.cpp utf8.cpp)
add_library(carm::util ALIAS carm_util)
target_include_directories(carm_util PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_compile_features(carm_util PUBLIC cxx_std_17)

