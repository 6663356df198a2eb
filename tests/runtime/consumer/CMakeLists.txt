# A program of someone else's that takes carm's runtime as integrators do: C only (no C++
# compiler is needed), either add_subdirectory(carm/runtime) or find_package(carm) after an
# install. tests/runtime/CMakeLists.txt configures and builds it both ways.
cmake_minimum_required(VERSION 3.20)
project(carm_consumer LANGUAGES C)
set(CARM_CONSUMER_MODE "subdirectory" CACHE STRING "subdirectory or package")
if(CARM_CONSUMER_MODE STREQUAL "subdirectory")
  add_subdirectory(${CARM_SOURCE_DIR}/runtime carm_runtime)
else()
  find_package(carm 0.1 REQUIRED)
endif()
add_executable(consumer consumer.c)
target_link_libraries(consumer PRIVATE carm::runtime)
add_executable(consumer_f32 consumer.c)
target_link_libraries(consumer_f32 PRIVATE carm::runtime_f32)
