# CMake toolchain file: a Cortex-M4F (FPv4-SP-D16 FPU, hard-float ABI) with zig's clang from
# pip (pip install ziglang), the cross compiler impgen's own firmware checks use; the -mcpu
# spelling is impgen.firmware's m4f core (one that leaves out the FPU gives soft-float code).
# zig is found through the Python given by -DIMPGEN_PYTHON=... (default: python3 on PATH).
# Bare metal: no startup code or linker script here, so CMake's compiler checks build a
# static library instead of linking a program. C only (zig c++ would build libc++ first).
set(CMAKE_SYSTEM_NAME Generic)
set(CMAKE_SYSTEM_PROCESSOR arm)
set(CMAKE_TRY_COMPILE_PLATFORM_VARIABLES IMPGEN_PYTHON)
if(NOT IMPGEN_PYTHON)
  find_program(IMPGEN_PYTHON NAMES python3 python REQUIRED)
endif()
execute_process(
  COMMAND "${IMPGEN_PYTHON}" -c
          "import os, ziglang; print(os.path.join(os.path.dirname(ziglang.__file__), 'zig'))"
  OUTPUT_VARIABLE IMPGEN_ZIG OUTPUT_STRIP_TRAILING_WHITESPACE RESULT_VARIABLE failed)
if(failed)
  message(FATAL_ERROR "${IMPGEN_PYTHON} has no ziglang (pip install ziglang)")
endif()
set(CMAKE_C_COMPILER "${IMPGEN_ZIG}" cc)
set(CMAKE_C_COMPILER_TARGET thumb-freestanding-eabihf)
# As impgen.firmware compiles: freestanding, no unwind tables, and no UBSan (zig's default
# without -O, whose run-time library a bare-metal image does not have).
set(CMAKE_C_FLAGS_INIT "-mcpu=cortex_m4+vfp4d16sp -ffreestanding -fno-unwind-tables \
-fno-asynchronous-unwind-tables -fno-sanitize=undefined")
# zig's archiver, as zig ar (CMAKE_AR takes no arguments)
set(CMAKE_C_ARCHIVE_CREATE "\"${IMPGEN_ZIG}\" ar qc <TARGET> <LINK_FLAGS> <OBJECTS>")
set(CMAKE_C_ARCHIVE_APPEND "\"${IMPGEN_ZIG}\" ar q <TARGET> <LINK_FLAGS> <OBJECTS>")
set(CMAKE_C_ARCHIVE_FINISH "\"${IMPGEN_ZIG}\" ranlib <TARGET>")
set(CMAKE_TRY_COMPILE_TARGET_TYPE STATIC_LIBRARY)
