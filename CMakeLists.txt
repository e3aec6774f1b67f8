cmake_minimum_required(VERSION 3.22)
project(clumpkit VERSION 0.2.0 LANGUAGES CXX)
# The libraries' SOVERSION is MAJOR.MINOR: before 1.0 a minor version may change the ABI.

# Everything a user builds lands in build/bin and build/lib, so the README can name fixed paths.
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
set(CMAKE_LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)
set(CMAKE_ARCHIVE_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

# CI sets CI=true; warnings are errors there and advice elsewhere.
if(DEFINED ENV{CI})
  set(_clumpkit_werror_default ON)
else()
  set(_clumpkit_werror_default OFF)
endif()
option(CLUMPKIT_WERROR "Treat compiler warnings as errors" ${_clumpkit_werror_default})
option(CLUMPKIT_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(CLUMPKIT_BUILD_TESTS "Build the GoogleTest suites" ON)
option(CLUMPKIT_BUILD_BENCHMARKS "Build the Google Benchmark programs" ON)
option(BUILD_SHARED_LIBS "Build shared libraries" ON)

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(ClumpkitWarnings)
include(ClumpkitLibrary)

include(GNUInstallDirs)
# Installed programs find the installed libraries without LD_LIBRARY_PATH.
set(CMAKE_INSTALL_RPATH "$ORIGIN/../${CMAKE_INSTALL_LIBDIR}")
set(CMAKE_BUILD_RPATH_USE_ORIGIN ON)

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(OpenMP REQUIRED COMPONENTS CXX)
find_package(CGAL REQUIRED)
find_package(assimp REQUIRED)
find_package(CLI11 REQUIRED)

add_subdirectory(libdem)
add_subdirectory(libclump)
add_subdirectory(libcompact)
add_subdirectory(apps)

if(CLUMPKIT_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()

include(ClumpkitInstall)
