# A CMake project that uses impgen's generated C: the library target impgen::planar2 from
# generated/planar2/planar2.cmake, a controller step in C (control.c) linked to it, and two
# host programs that run the step on the same states, one in C (app.c) and one through the
# C++ layer planar2.hpp (app.cpp). Cross-compiled for a bare-metal core (a toolchain file
# from toolchains/), only the library and the controller step are built.
#
#   cmake -S examples/cmake -B build/cmake && cmake --build build/cmake && build/cmake/app_c
#   impgen compile specs/planar2.yaml --precision single -o build/planar2f
#   cmake -S examples/cmake -B build/cmake-f -DPLANAR2_DIR=build/planar2f        (float build)
#   cmake -S examples/cmake -B build/cmake-m4f -DPLANAR2_DIR=build/planar2f \
#         -DCMAKE_TOOLCHAIN_FILE=$PWD/examples/cmake/toolchains/arm-none-eabi-m4f.cmake
cmake_minimum_required(VERSION 3.15)
project(impgen_cmake_example LANGUAGES C)
if(NOT CMAKE_CROSSCOMPILING)
  enable_language(CXX)  # before the include, so that impgen::planar2 asks for C++17
endif()

# Warnings are errors, for this example and for the generated library (GCC and Clang).
if(CMAKE_C_COMPILER_ID MATCHES "GNU|Clang")
  add_compile_options(-Wall -Wextra -pedantic -Werror)
endif()

# The generated folder: the committed double build unless told otherwise.
set(PLANAR2_DIR "${CMAKE_CURRENT_SOURCE_DIR}/../../generated/planar2" CACHE PATH
    "output folder of impgen compile specs/planar2.yaml")
include("${PLANAR2_DIR}/planar2.cmake")

add_library(control STATIC control.c)
target_link_libraries(control PUBLIC impgen::planar2)
# float or double, as the generated build (planar2.cmake sets impgen_planar2_REAL)
target_compile_definitions(control PUBLIC REAL=${impgen_planar2_REAL})
set_target_properties(control PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON C_EXTENSIONS OFF)

if(NOT CMAKE_CROSSCOMPILING)
  add_executable(app_c app.c)
  target_link_libraries(app_c PRIVATE control)
  add_executable(app_cpp app.cpp)
  target_link_libraries(app_cpp PRIVATE impgen::planar2)
endif()
