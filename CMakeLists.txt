cmake_minimum_required(VERSION 3.20)
include(cmake/carm_version.cmake)  # the version is carm.h's, and only there
project(carm VERSION ${CARM_HEADER_VERSION} DESCRIPTION "C-arm geometric calibration" LANGUAGES C)

# -DCARM_RUNTIME_ONLY=ON: the C99 runtime, carm-query and their tests, with a C compiler
# alone (docs/runtime.md, "Building and installing"). Cross builds (Cortex-M, qemu-user
# targets) build the same set.
option(CARM_RUNTIME_ONLY "Build only the C99 runtime, carm-query and their tests" OFF)
if(CARM_RUNTIME_ONLY)
  set(_carm_full OFF)
else()
  set(_carm_full ON)
endif()
option(CARM_BUILD_FITTER "Build the C++ fitter, the simulator and the host tools" ${_carm_full})
option(CARM_BUILD_TESTS "Build the tests and register them with CTest" ON)
option(CARM_BUILD_BENCH "Build the benchmarks in bench/" ${_carm_full})
option(CARM_TARGET_TESTS "Register the cross-compiled emulator tests (needs qemu)" ${_carm_full})
option(CARM_SANITIZE "Build the runtime tests with ASan and UBSan" OFF)
option(CARM_WERROR "Treat the C++ warnings (-Wall -Wextra) as errors; CI turns it on" OFF)

# C++ is for the fitter, and for the runtime tests' C++17 header check where a C++ compiler
# exists; the runtime itself needs only C.
if(CARM_BUILD_FITTER)
  enable_language(CXX)
elseif(NOT CARM_RUNTIME_ONLY)
  include(CheckLanguage)
  check_language(CXX)
  if(CMAKE_CXX_COMPILER)
    enable_language(CXX)
  endif()
endif()

# Every C++ target of the project warns with -Wall -Wextra (the C runtime has its own,
# stricter flags in runtime/CMakeLists.txt); CI makes them errors.
add_compile_options($<$<COMPILE_LANGUAGE:CXX>:-Wall> $<$<COMPILE_LANGUAGE:CXX>:-Wextra>)
if(CARM_WERROR)
  add_compile_options($<$<COMPILE_LANGUAGE:CXX>:-Werror>)
endif()

set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
set(CARM_SHARED_DIR "${CMAKE_SOURCE_DIR}/../shared" CACHE PATH
    "The read-only shared folder (paper, MODEL.md, data/) beside the project")
# The project's Python environment that tools/setup creates (numpy, pytest, itk-rtk,
# the carm binding). Tests that need it are skipped, with a message, where it is absent.
set(CARM_VENV_PYTHON "${CMAKE_SOURCE_DIR}/.venv/bin/python" CACHE FILEPATH
    "Python of the project's virtual environment (tools/setup creates it)")

add_subdirectory(runtime)

if(CARM_BUILD_FITTER)
  # The provenance the fitter and its tools write and print: carm.h's version.
  add_compile_definitions(CARM_FITTER_VERSION="${CARM_HEADER_VERSION}")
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
