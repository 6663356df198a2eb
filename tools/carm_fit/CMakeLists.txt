# carm-fit: the calibration command line, a front end over calibrate() (fitter/calib) and the
# fit report (fitter/plot: its JSON and its SVG). The argument parser and the one-pass dataset
# input are a library so tests/cli can test them without running a fit.
add_library(carm_fit_cli STATIC args.cpp dataset_input.cpp)
target_include_directories(carm_fit_cli PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(carm_fit_cli PUBLIC carm_model carm_dataset carm_util carm_detect_options)

add_executable(carm-fit main.cpp image_input.cpp)
target_link_libraries(carm-fit PRIVATE carm_fit_cli carm_calib carm_blob carm_dataset
                      carm_truth carm_util carm_plot carm_detect carm_board cjson)
