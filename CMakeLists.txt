cmake_minimum_required(VERSION 3.20)
project(carm VERSION 0.1.0 DESCRIPTION "C-arm geometric calibration" LANGUAGES C CXX)

# Cross builds (Cortex-M, qemu-user targets) compile only the runtime and its tests:
# they pass -DCARM_BUILD_FITTER=OFF.
option(CARM_BUILD_FITTER "Build the C++ fitter, the simulator and the host tools" ON)
option(CARM_BUILD_TESTS "Build the tests and register them with CTest" ON)
option(CARM_BUILD_BENCH "Build the benchmarks in bench/" ON)
option(CARM_TARGET_TESTS "Register the cross-compiled emulator tests (needs qemu)" ON)
option(CARM_SANITIZE "Build the runtime tests with ASan and UBSan" OFF)

set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
set(CARM_SHARED_DIR "${CMAKE_SOURCE_DIR}/../shared" CACHE PATH
    "The read-only shared folder (paper, MODEL.md, data/) beside the project")

add_subdirectory(runtime)

if(CARM_BUILD_FITTER)
  add_subdirectory(fitter)
endif()
add_subdirectory(tools)

if(CARM_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()

if(CARM_BUILD_BENCH AND CARM_BUILD_FITTER)
  add_subdirectory(bench)
endif()
