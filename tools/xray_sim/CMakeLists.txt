# The X-ray image renderer (library) and carm-xray-sim (its command line).
find_package(OpenCV REQUIRED COMPONENTS core imgproc)
add_library(carm_xray_sim STATIC xray_sim.cpp beads_render.cpp)
add_library(carm::xray_sim ALIAS carm_xray_sim)
target_include_directories(carm_xray_sim PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_compile_features(carm_xray_sim PUBLIC cxx_std_17)
target_link_libraries(carm_xray_sim PUBLIC carm_board carm_model opencv_core PRIVATE opencv_imgproc)
add_executable(carm-xray-sim main.cpp)
target_link_libraries(carm-xray-sim PRIVATE carm_xray_sim carm_sim carm_dataset carm_imageio carm_cli_options carm_util)
