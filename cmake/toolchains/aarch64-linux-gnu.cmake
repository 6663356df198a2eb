# aarch64 Linux (little-endian, 64-bit): cross gcc from Debian, run under qemu-user
# (qemu-aarch64 -L /usr/aarch64-linux-gnu). Only the runtime and its tests build here: configure the
# root project with -DCARM_BUILD_FITTER=OFF -DCARM_BUILD_BENCH=OFF.
set(CMAKE_SYSTEM_NAME Linux)
set(CMAKE_SYSTEM_PROCESSOR aarch64)
set(CARM_TARGET_KIND aarch64 CACHE STRING "Emulator the runner script uses (tests/targets)")

set(CMAKE_C_COMPILER aarch64-linux-gnu-gcc)
set(CMAKE_CXX_COMPILER aarch64-linux-gnu-g++)
set(CMAKE_FIND_ROOT_PATH /usr/aarch64-linux-gnu)

set(CMAKE_CROSSCOMPILING_EMULATOR
    bash "${CMAKE_CURRENT_LIST_DIR}/../../tests/targets/run_on_target.sh" aarch64)

set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_PACKAGE ONLY)
