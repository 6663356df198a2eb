add_executable(carm-detect main.cpp)
target_link_libraries(carm-detect PRIVATE carm_detect carm_board carm_dataset carm_imageio opencv_imgcodecs carm_cli_options carm_util)
