# carm-check: an installed calibration against a few new views of the board. The model
# file, the board pose and the check itself are a library, shared with carm-diff and
# tested by tests/check. The input path is carm-fit's (tools/carm_fit/dataset_input.*,
# image_input.*): image_input.cpp is compiled here from there, not copied.
find_package(OpenCV REQUIRED COMPONENTS core calib3d)
add_library(carm_verify STATIC model_file.cpp board_pose.cpp check.cpp check_report.cpp)
target_include_directories(carm_verify PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(carm_verify PUBLIC carm::runtime carm_model carm_dataset carm_truth carm_util
                      PRIVATE carm_plot cjson opencv_core opencv_calib3d)

add_executable(carm-check main.cpp ${PROJECT_SOURCE_DIR}/tools/carm_fit/image_input.cpp)
target_include_directories(carm-check PRIVATE ${PROJECT_SOURCE_DIR}/tools/carm_fit)
target_link_libraries(carm-check PRIVATE carm_verify carm_fit_cli carm_cli_options carm_detect_options carm_detect
                      carm_board carm_imageio carm_dataset carm_util cjson)
