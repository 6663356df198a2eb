# A program of someone else's that links the installed fitter: find_package(carm COMPONENTS
# fit) after an install, carm::fit for the calibration and carm::runtime to load what it
# writes. tests/package/run_fit_consumer.cmake configures, builds and runs it.
cmake_minimum_required(VERSION 3.20)
project(carm_fit_consumer LANGUAGES C CXX)
find_package(carm 0.1 REQUIRED COMPONENTS fit)
add_executable(fit_consumer fit_consumer.cpp)
target_link_libraries(fit_consumer PRIVATE carm::fit carm::runtime)
