# CMake toolchain file: a Cortex-M4F (FPv4-SP-D16 FPU, hard-float ABI) with arm-none-eabi-gcc
# (Debian: apt-get install gcc-arm-none-eabi libnewlib-arm-none-eabi). The flags are those of
# impgen.firmware's m4f core. Bare metal: no startup code or linker script here, so CMake's
# compiler checks build a static library instead of linking a program.
set(CMAKE_SYSTEM_NAME Generic)
set(CMAKE_SYSTEM_PROCESSOR arm)
set(CMAKE_C_COMPILER arm-none-eabi-gcc)
set(CMAKE_CXX_COMPILER arm-none-eabi-g++)
set(CMAKE_C_FLAGS_INIT "-mcpu=cortex-m4 -mfpu=fpv4-sp-d16 -mfloat-abi=hard -mthumb")
set(CMAKE_CXX_FLAGS_INIT "${CMAKE_C_FLAGS_INIT}")
set(CMAKE_TRY_COMPILE_TARGET_TYPE STATIC_LIBRARY)
