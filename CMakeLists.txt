# normalkit's compiled kernels (native/), built by scikit-build-core when the package is installed.
cmake_minimum_required(VERSION 3.18)
project(normalkit_native LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

find_package(Python 3.10 COMPONENTS Interpreter Development.Module REQUIRED)
execute_process(COMMAND "${Python_EXECUTABLE}" -m nanobind --cmake_dir
                OUTPUT_STRIP_TRAILING_WHITESPACE OUTPUT_VARIABLE nanobind_ROOT)
find_package(nanobind CONFIG REQUIRED)
find_package(Threads REQUIRED)

nanobind_add_module(_native NB_STATIC native/kernels.cpp)
# The same bytes on every CPU: no FMA contraction (GCC contracts by default outside ISO mode), no fast-math,
# no -march=native (NORMALKIT_MARCH picks a target for the cross-CPU test build only).
target_compile_options(_native PRIVATE -O3 -ffp-contract=off -fno-fast-math -fno-finite-math-only)
if(DEFINED ENV{NORMALKIT_MARCH})
  target_compile_options(_native PRIVATE -march=$ENV{NORMALKIT_MARCH})
endif()
if(DEFINED ENV{NORMALKIT_SANITIZE})
  target_compile_options(_native PRIVATE -fsanitize=address,undefined -fno-omit-frame-pointer)
  target_link_options(_native PRIVATE -fsanitize=address,undefined)
endif()
target_link_libraries(_native PRIVATE Threads::Threads)
install(TARGETS _native LIBRARY DESTINATION normalkit)
