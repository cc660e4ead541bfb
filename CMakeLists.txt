cmake_minimum_required(VERSION 3.25)
project(isphdem VERSION 0.1 LANGUAGES C CXX)

# isphdem: stabilized ISPH for the unified Darcy-Brinkman equations (isph/), coupled to the
# LIGGGHTS DEM engine through fix styles (coupling/), after Tsuji, Asai & Kasama (2023).

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
list(APPEND CMAKE_MODULE_PATH "${CMAKE_CURRENT_SOURCE_DIR}/cmake")

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(ISPHDEM_WERROR "Treat compiler warnings as errors (CI turns this on)" OFF)
option(ISPHDEM_ASAN "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(ISPHDEM_TESTS "Build the C++ unit tests" ON)

# ---- dependencies, each with a message saying what to install -------------------------------
find_package(MPI REQUIRED COMPONENTS CXX)
find_package(Eigen3 3.4 NO_MODULE)
if(NOT Eigen3_FOUND)
  message(FATAL_ERROR "Eigen 3.4 not found: install Debian's libeigen3-dev (scripts/setup does)")
endif()
set(HDF5_PREFER_PARALLEL ON)
find_package(HDF5 COMPONENTS C)
if(NOT HDF5_FOUND)
  message(FATAL_ERROR "HDF5 not found: install Debian's libhdf5-openmpi-dev (scripts/setup does)")
endif()
if(NOT HDF5_IS_PARALLEL)
  message(FATAL_ERROR "HDF5 found at ${HDF5_INCLUDE_DIRS} is not the parallel build: "
                      "install libhdf5-openmpi-dev and remove a serial libhdf5-dev from the path")
endif()
find_package(hypre REQUIRED)
find_package(LIGGGHTS REQUIRED)
find_package(OpenMP COMPONENTS CXX)

# ---- warnings and sanitizers for our own targets ---------------------------------------------
add_library(isphdem_warnings INTERFACE)
target_compile_options(isphdem_warnings INTERFACE -Wall -Wextra -Wpedantic)
if(ISPHDEM_WERROR)
  target_compile_options(isphdem_warnings INTERFACE -Werror)
endif()
if(ISPHDEM_ASAN)
  target_compile_options(isphdem_warnings INTERFACE -fsanitize=address,undefined -fno-omit-frame-pointer)
  target_link_options(isphdem_warnings INTERFACE -fsanitize=address,undefined)
endif()

add_subdirectory(isph)
add_subdirectory(coupling)

if(ISPHDEM_TESTS)
  enable_testing()
  add_subdirectory(tests/unit)
endif()
