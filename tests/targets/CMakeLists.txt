# Emulated targets: the runtime and its tests cross-compiled and run under qemu, plus the
# runtime tests in an ASan/UBSan build. See tests/targets/README.md.
#
# Two modes:
# - Inside a cross build (a toolchain file of cmake/toolchains/ set CARM_TARGET_KIND): build
#   a smoke test and the must-fail test for this target. The toolchain's
#   CMAKE_CROSSCOMPILING_EMULATOR (run_on_target.sh) makes every add_test of the build,
#   tests/runtime's included, run under the emulator.
# - In the host build with CARM_TARGET_TESTS: configure and build the root project once per
#   target (ExternalProject, -DCARM_BUILD_FITTER=OFF: runtime + its tests only), then
#   register one CTest test per target that runs that build's own CTest, and the must-fail
#   test of each target at top level.

if(CMAKE_CROSSCOMPILING AND DEFINED CARM_TARGET_KIND)
  set(_kinds double)
  if(TARGET carm_runtime_f32)
    list(APPEND _kinds f32)
  endif()
  foreach(_k IN LISTS _kinds)
    set(_exe carm_target_smoke_${_k})
    add_executable(${_exe} target_smoke.c)
    if(_k STREQUAL "f32")
      target_link_libraries(${_exe} PRIVATE carm_runtime_f32)
    else()
      target_link_libraries(${_exe} PRIVATE carm_runtime)
    endif()
    set_target_properties(${_exe} PROPERTIES C_STANDARD 99 C_EXTENSIONS OFF)
    add_test(NAME target_smoke_${_k} COMMAND ${_exe})
    set_tests_properties(target_smoke_${_k} PROPERTIES
      SKIP_RETURN_CODE 77 PASS_REGULAR_EXPRESSION "[0-9]+ passed, 0 failed")
  endforeach()

  add_executable(carm_target_must_fail must_fail.c)
  target_link_libraries(carm_target_must_fail PRIVATE carm_runtime)
  set_target_properties(carm_target_must_fail PROPERTIES C_STANDARD 99 C_EXTENSIONS OFF)
  add_test(NAME target_must_fail COMMAND carm_target_must_fail)
  set_tests_properties(target_must_fail PROPERTIES WILL_FAIL TRUE SKIP_RETURN_CODE 77)
  return()
endif()

if(NOT CARM_TARGET_TESTS OR CMAKE_CROSSCOMPILING)
  return()
endif()

include(ExternalProject)

set(_runner ${CMAKE_CURRENT_SOURCE_DIR}/run_on_target.sh)
set(_toolchains ${PROJECT_SOURCE_DIR}/cmake/toolchains)
set(_sub_type ${CMAKE_BUILD_TYPE})
if(NOT _sub_type)
  set(_sub_type RelWithDebInfo)
endif()
# Sub-builds run one after another (Ninja's console pool) with 2 jobs each: the CI machine
# has 2 cores.
set(_sub_build_cmd ${CMAKE_COMMAND} --build <BINARY_DIR> -j 2)

# carm_add_target_build(NAME <kind> COMPILER <exe>... EMULATOR <exe> [TOOLCHAIN <file>]
#                       [SPECS <file>] [NATIVE] [CMAKE_ARGS ...])
# COMPILER: every program the toolchain needs (C and C++: the root project enables both).
# SPECS: a gcc specs file the first compiler must find (picolibc).
# NATIVE: the sub-build runs on this machine (no emulator), so all of its tests run.
function(carm_add_target_build)
  cmake_parse_arguments(A "NATIVE" "NAME;EMULATOR;TOOLCHAIN;SPECS" "COMPILER;CMAKE_ARGS" ${ARGN})
  set(bin ${CMAKE_BINARY_DIR}/targets/${A_NAME})
  set(missing "")
  foreach(prog IN LISTS A_COMPILER)
    string(MAKE_C_IDENTIFIER "${prog}" id)
    find_program(CARM_TOOL_${id} ${prog})
    if(NOT CARM_TOOL_${id})
      list(APPEND missing ${prog})
    endif()
  endforeach()
  if(A_SPECS AND NOT missing)
    list(GET A_COMPILER 0 cc)
    execute_process(COMMAND ${cc} -print-file-name=${A_SPECS} OUTPUT_VARIABLE specs
                    OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
    if(NOT IS_ABSOLUTE "${specs}" OR NOT EXISTS "${specs}")
      list(APPEND missing "${A_SPECS} (picolibc-arm-none-eabi)")
    endif()
  endif()
  if(missing)
    list(JOIN missing ", " missing)
    message(STATUS "carm: target tests for ${A_NAME} skipped: ${missing} not found")
    add_test(NAME target_${A_NAME} COMMAND bash -c
      "echo 'SKIPPED: ${missing} not found; run tools/setup'; exit 77")
    set_tests_properties(target_${A_NAME} PROPERTIES SKIP_RETURN_CODE 77)
    return()
  endif()
  set(args -DCARM_BUILD_FITTER=OFF -DCARM_BUILD_BENCH=OFF -DCARM_TARGET_TESTS=OFF
           -DCMAKE_BUILD_TYPE=${_sub_type} ${A_CMAKE_ARGS})
  if(A_TOOLCHAIN)
    list(APPEND args -DCMAKE_TOOLCHAIN_FILE=${_toolchains}/${A_TOOLCHAIN})
  endif()
  ExternalProject_Add(carm_target_build_${A_NAME}
    SOURCE_DIR ${PROJECT_SOURCE_DIR}
    BINARY_DIR ${bin}
    CMAKE_ARGS ${args}
    BUILD_COMMAND ${_sub_build_cmd}
    INSTALL_COMMAND ""
    BUILD_ALWAYS TRUE  # the sources are this tree: let the sub-build decide what is stale
    USES_TERMINAL_CONFIGURE TRUE
    USES_TERMINAL_BUILD TRUE)
  set(native "")
  if(A_NATIVE)
    set(native --native)
  endif()
  add_test(NAME target_${A_NAME}
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/ctest_subbuild.sh ${A_EMULATOR} ${bin}
            ${CMAKE_CTEST_COMMAND} ${native})
  # COST: start the long emulated runs first, so they overlap the rest of the suite.
  set_tests_properties(target_${A_NAME} PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 2400 COST 1000)
  set(CARM_TARGET_BIN_${A_NAME} ${bin} PARENT_SCOPE)
endfunction()

# The must-fail program of a target must leave its emulator with a failing status: once as
# a plain WILL_FAIL test, once checking the exact status and message (WILL_FAIL alone would
# also pass on a crash or a timeout).
function(carm_add_must_fail kind exe)
  add_test(NAME target_${kind}_must_fail COMMAND bash ${_runner} ${kind} ${exe})
  set_tests_properties(target_${kind}_must_fail PROPERTIES
    WILL_FAIL TRUE SKIP_RETURN_CODE 77 REQUIRED_FILES ${exe})
  add_test(NAME target_${kind}_must_fail_status
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/expect_status.sh ${kind} ${exe} 1
            "0 passed, 1 failed")
  set_tests_properties(target_${kind}_must_fail_status PROPERTIES
    SKIP_RETURN_CODE 77 REQUIRED_FILES ${exe})
endfunction()

carm_add_target_build(NAME m4f COMPILER arm-none-eabi-gcc arm-none-eabi-g++
                      EMULATOR qemu-system-arm SPECS picolibc.specs
                      TOOLCHAIN arm-none-eabi-cortex-m4f.cmake)
carm_add_target_build(NAME aarch64 COMPILER aarch64-linux-gnu-gcc aarch64-linux-gnu-g++
                      EMULATOR qemu-aarch64 TOOLCHAIN aarch64-linux-gnu.cmake)
carm_add_target_build(NAME s390x COMPILER s390x-linux-gnu-gcc s390x-linux-gnu-g++
                      EMULATOR qemu-s390x TOOLCHAIN s390x-linux-gnu.cmake)
foreach(_t m4f aarch64 s390x)
  if(DEFINED CARM_TARGET_BIN_${_t})
    set(_suffix "")
    if(_t STREQUAL "m4f")
      set(_suffix .elf)
    endif()
    carm_add_must_fail(${_t} ${CARM_TARGET_BIN_${_t}}/bin/carm_target_must_fail${_suffix})
  endif()
endforeach()

# The runtime tests again, built with -fsanitize=address,undefined (CARM_SANITIZE) by the
# host compiler. Skipped when this build is already sanitized.
if(NOT CARM_SANITIZE AND CMAKE_C_COMPILER_ID MATCHES "GNU|Clang")
  carm_add_target_build(NAME sanitize COMPILER ${CMAKE_C_COMPILER} ${CMAKE_CXX_COMPILER}
                        EMULATOR bash NATIVE
                        CMAKE_ARGS -DCARM_SANITIZE=ON
                                   -DCMAKE_C_COMPILER=${CMAKE_C_COMPILER}
                                   -DCMAKE_CXX_COMPILER=${CMAKE_CXX_COMPILER})
  # ... and proof that the flags reached the runtime and its tests.
  if(CMAKE_NM AND DEFINED CARM_TARGET_BIN_sanitize)
    set(_s ${CARM_TARGET_BIN_sanitize})
    add_test(NAME target_sanitize_instrumented
      COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/check_sanitized.sh ${CMAKE_NM}
              ${_s}/runtime/libcarm_runtime.a ${_s}/runtime/libcarm_runtime_f32.a
              ${_s}/bin/carm_runtime_unit ${_s}/bin/carm_runtime_unit_f32)
  endif()
endif()
