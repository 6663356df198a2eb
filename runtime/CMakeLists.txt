# The C99 runtime (libm only): carm::runtime (double) and carm::runtime_f32 (float). The
# float library's public symbols end in _f32 (carm.h, under CARM_SINGLE_PRECISION), so the
# two share no symbol and one program may link both (tests/runtime carm_runtime_dual).
# Works in a cross build that configures only the runtime and its tests
# (-DCARM_BUILD_FITTER=OFF, e.g. arm-none-eabi).
include(GNUInstallDirs)

set(CARM_RUNTIME_SOURCES
  carm_batch.c
  carm_crc32.c
  carm_eval.c
  carm_info.c
  carm_load.c
  carm_project.c
  carm_render.c
  carm_status.c
  carm_version.c)

# The runtime's version is carm.h's CARM_VERSION_* (cmake/carm_version.cmake reads it), also
# when a program takes only this folder with add_subdirectory(carm/runtime).
include(${CMAKE_CURRENT_SOURCE_DIR}/../cmake/carm_version.cmake)
set(CARM_RUNTIME_VERSION ${CARM_HEADER_VERSION})

# libm: always on bare metal (newlib / picolibc ship it), elsewhere only where it exists.
if(CMAKE_SYSTEM_NAME STREQUAL "Generic")
  set(CARM_LIBM m)
else()
  include(CheckLibraryExists)
  check_library_exists(m cos "" CARM_HAVE_LIBM)
  set(CARM_LIBM "")
  if(CARM_HAVE_LIBM)
    set(CARM_LIBM m)
  endif()
endif()

function(carm_add_runtime name export_name)
  add_library(${name} STATIC ${CARM_RUNTIME_SOURCES})
  add_library(carm::${export_name} ALIAS ${name})
  set_target_properties(${name} PROPERTIES
    C_STANDARD 99
    C_STANDARD_REQUIRED ON
    C_EXTENSIONS OFF
    EXPORT_NAME ${export_name}
    POSITION_INDEPENDENT_CODE ON)
  target_include_directories(${name} PUBLIC
    $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/../include>
    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
  target_compile_options(${name} PRIVATE
    $<$<C_COMPILER_ID:GNU,Clang,AppleClang>:-pedantic -Wall -Wextra -Werror>)
  if(CARM_LIBM)
    target_link_libraries(${name} PRIVATE ${CARM_LIBM})
  endif()
  # CARM_SANITIZE (top level): instrument the libraries too, so the runtime tests find bugs
  # inside them; users of the instrumented library link the sanitizer runtimes.
  if(CARM_SANITIZE)
    target_compile_options(${name} PRIVATE
      -fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer)
    target_link_options(${name} INTERFACE -fsanitize=address,undefined)
  endif()
endfunction()

carm_add_runtime(carm_runtime runtime)
carm_add_runtime(carm_runtime_f32 runtime_f32)
target_compile_definitions(carm_runtime_f32 PUBLIC CARM_SINGLE_PRECISION)

# Packaging: find_package(carm) then target_link_libraries(app carm::runtime).
set(CARM_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/carm)
install(TARGETS carm_runtime carm_runtime_f32 EXPORT carmTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(FILES ${CMAKE_CURRENT_SOURCE_DIR}/../include/carm/carm.h
  ${CMAKE_CURRENT_SOURCE_DIR}/../include/carm/carm_batch.h
  ${CMAKE_CURRENT_SOURCE_DIR}/../include/carm/carm_render.h
  DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/carm)
install(EXPORT carmTargets NAMESPACE carm:: DESTINATION ${CARM_CMAKE_DIR})
include(CMakePackageConfigHelpers)
configure_package_config_file(carmConfig.cmake.in ${CMAKE_CURRENT_BINARY_DIR}/carmConfig.cmake
  INSTALL_DESTINATION ${CARM_CMAKE_DIR})
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/carmConfigVersion.cmake
  VERSION ${CARM_RUNTIME_VERSION} COMPATIBILITY SameMajorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/carmConfig.cmake
  ${CMAKE_CURRENT_BINARY_DIR}/carmConfigVersion.cmake DESTINATION ${CARM_CMAKE_DIR})
