# s390x Linux (big-endian, 64-bit: checks the byte-by-byte blob reader): cross gcc from
# Debian, run under qemu-user
# (qemu-s390x -L /usr/s390x-linux-gnu). Only the runtime and its tests build here: configure the
# root project with -DCARM_BUILD_FITTER=OFF -DCARM_BUILD_BENCH=OFF.
set(CMAKE_SYSTEM_NAME Linux)
set(CMAKE_SYSTEM_PROCESSOR s390x)
set(CARM_TARGET_KIND s390x CACHE STRING "Emulator the runner script uses (tests/targets)")

set(CMAKE_C_COMPILER s390x-linux-gnu-gcc)
set(CMAKE_CXX_COMPILER s390x-linux-gnu-g++)
set(CMAKE_FIND_ROOT_PATH /usr/s390x-linux-gnu)

set(CMAKE_CROSSCOMPILING_EMULATOR
    bash "${CMAKE_CURRENT_LIST_DIR}/../../tests/targets/run_on_target.sh" s390x)

set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_PACKAGE ONLY)
