# The carm._carm extension: nanobind bindings over the runtime's own C sources (the math is
# the runtime's; nothing is re-implemented here).
cmake_minimum_required(VERSION 3.18)
project(carm_python LANGUAGES C CXX)

set(CARM_ROOT ${CMAKE_CURRENT_SOURCE_DIR}/../..)
if(NOT EXISTS ${CARM_ROOT}/include/carm/carm.h)
  message(FATAL_ERROR "carm: ${CARM_ROOT}/include/carm/carm.h not found: build the Python "
                      "package from a carm checkout (pip install ./tools/python)")
endif()
file(GLOB CARM_RUNTIME_C CONFIGURE_DEPENDS ${CARM_ROOT}/runtime/*.c)

find_package(Python 3.9 COMPONENTS Interpreter Development.Module REQUIRED)
execute_process(COMMAND "${Python_EXECUTABLE}" -m nanobind --cmake_dir
                OUTPUT_STRIP_TRAILING_WHITESPACE OUTPUT_VARIABLE nanobind_ROOT)
find_package(nanobind CONFIG REQUIRED)

# the runtime as its own build does it: C99, no extensions, position-independent
add_library(carm_runtime_py STATIC ${CARM_RUNTIME_C})
set_target_properties(carm_runtime_py PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON
                                                 C_EXTENSIONS OFF POSITION_INDEPENDENT_CODE ON)
target_include_directories(carm_runtime_py PUBLIC ${CARM_ROOT}/include)
find_library(CARM_LIBM m)
if(CARM_LIBM)
  target_link_libraries(carm_runtime_py PRIVATE ${CARM_LIBM})
endif()

nanobind_add_module(_carm NB_STATIC src/carm_ext.cpp)
set_target_properties(_carm PROPERTIES CXX_STANDARD 17 CXX_STANDARD_REQUIRED ON)
target_link_libraries(_carm PRIVATE carm_runtime_py)
install(TARGETS _carm LIBRARY DESTINATION carm)
