add_executable(carm-detect main.cpp angles_from.cpp plate_pairing.cpp)
target_link_libraries(carm-detect PRIVATE carm_detect carm_board carm_dataset carm_imageio opencv_imgcodecs carm_cli_options carm_util carm_detect_options carm_fit_cli cjson)
