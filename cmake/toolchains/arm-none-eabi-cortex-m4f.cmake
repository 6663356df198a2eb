# Cortex-M4F bare metal (arm-none-eabi gcc + picolibc), run under qemu-system-arm
# (mps2-an386) with semihosting. Only the runtime and its tests build here: configure the
# root project with -DCARM_BUILD_FITTER=OFF -DCARM_BUILD_BENCH=OFF.
#
# Memory map of MPS2 AN386: 4 MiB code SRAM at 0x0 (vector table there), 4 MiB data SRAM at
# 0x20000000. picolibc.ld takes the layout from the __flash*/__ram* symbols.
set(CMAKE_SYSTEM_NAME Generic)
set(CMAKE_SYSTEM_PROCESSOR arm)
set(CARM_TARGET_KIND m4f CACHE STRING "Emulator the runner script uses (tests/targets)")

set(CMAKE_C_COMPILER arm-none-eabi-gcc)
set(CMAKE_CXX_COMPILER arm-none-eabi-g++)
set(CMAKE_EXECUTABLE_SUFFIX .elf)
set(CMAKE_EXECUTABLE_SUFFIX_C .elf)
set(CMAKE_EXECUTABLE_SUFFIX_CXX .elf)
# Compiler checks build a library, not a program, so they need no memory layout.
set(CMAKE_TRY_COMPILE_TARGET_TYPE STATIC_LIBRARY)

set(_carm_cpu "-mcpu=cortex-m4 -mthumb -mfpu=fpv4-sp-d16 -mfloat-abi=hard")
set(CMAKE_C_FLAGS_INIT "${_carm_cpu} --specs=picolibc.specs")
set(CMAKE_CXX_FLAGS_INIT "${_carm_cpu} --specs=picolibc.specs")
# The compile flags (with the specs) are on the link line too. crt0-semihost: main's return
# value leaves qemu through SYS_EXIT(_EXTENDED).
# 256 KiB of stack: the tests keep carm_model (19.2 KiB in double, 9.7 KiB in float with
# the default limits; some tests hold two) and golden buffers on it.
set(CMAKE_EXE_LINKER_FLAGS_INIT
    "--oslib=semihost --crt0=semihost \
-Wl,--defsym=__flash=0x0 -Wl,--defsym=__flash_size=0x400000 \
-Wl,--defsym=__ram=0x20000000 -Wl,--defsym=__ram_size=0x400000 \
-Wl,--defsym=__stack_size=0x40000")

set(CMAKE_CROSSCOMPILING_EMULATOR
    bash "${CMAKE_CURRENT_LIST_DIR}/../../tests/targets/run_on_target.sh" m4f)

set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_PACKAGE ONLY)
