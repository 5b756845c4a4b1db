cmake_minimum_required(VERSION 3.25)
project(entangle VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(ENTANGLE_WERROR "Treat warnings as errors" OFF)
option(ENTANGLE_BUILD_TESTS "Build the test suite" ON)
option(ENTANGLE_BUILD_BENCH "Build the benchmarks" ON)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(yaml-cpp REQUIRED)
find_package(CLI11 CONFIG REQUIRED)
find_package(fmt REQUIRED)
find_package(spdlog REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
# FindHDF5 checks its C library with the C compiler.
enable_language(C)
find_package(HDF5 REQUIRED COMPONENTS C)
find_package(OpenMP REQUIRED COMPONENTS CXX)
find_package(PkgConfig REQUIRED)
list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
find_package(SuiteSparseLibs REQUIRED)

# Version and git commit, recorded in every output folder.
execute_process(COMMAND git rev-parse --short=12 HEAD
  WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}
  OUTPUT_VARIABLE ENTANGLE_GIT_COMMIT OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
if(NOT ENTANGLE_GIT_COMMIT)
  set(ENTANGLE_GIT_COMMIT "unknown")
endif()

add_library(entangle_warnings INTERFACE)
target_compile_options(entangle_warnings INTERFACE -Wall -Wextra -Wpedantic -Wshadow
  -Wnon-virtual-dtor -Wold-style-cast -Wcast-align -Woverloaded-virtual)
if(ENTANGLE_WERROR)
  target_compile_options(entangle_warnings INTERFACE -Werror)
endif()

add_subdirectory(src/entangle)
add_subdirectory(apps/entangle)

if(ENTANGLE_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(ENTANGLE_BUILD_BENCH)
  add_subdirectory(bench)
endif()
