cmake_minimum_required(VERSION 3.25)
project(Kerf VERSION 0.2.0 LANGUAGES C CXX
        DESCRIPTION "Tag-based object-centred pose server for augmented woodworking")

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(KERF_WERROR "Treat warnings as errors" ON)
option(KERF_BUILD_TESTS "Build the test suite" ON)
option(KERF_BUILD_BENCH "Build the benchmarks" ON)
option(KERF_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_C_COMPILER_LAUNCHER ${CCACHE_PROGRAM})
  set(CMAKE_CXX_COMPILER_LAUNCHER ${CCACHE_PROGRAM})
endif()

# Debian's multiarch library folder whatever the prefix (docs/install.md).
if(CMAKE_LIBRARY_ARCHITECTURE)
  set(CMAKE_INSTALL_LIBDIR lib/${CMAKE_LIBRARY_ARCHITECTURE} CACHE PATH "object code libraries")
endif()
include(GNUInstallDirs)
include(cmake/KerfWarnings.cmake)
include(cmake/KerfVersion.cmake)

# Real data the tests read in place (never copied into the project): the STag
# codebooks, TSLAM's maps and calibration files. A clone sits beside ../shared.
set(KERF_SHARED_DATA_DIR "${CMAKE_SOURCE_DIR}/../shared/data" CACHE PATH
    "Folder with STag codebooks, TSLAM scans and calibration files")
get_filename_component(KERF_SHARED_DATA_DIR "${KERF_SHARED_DATA_DIR}" ABSOLUTE)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(OpenCV 4.6 REQUIRED COMPONENTS core imgproc imgcodecs videoio calib3d features2d aruco)
find_package(Threads REQUIRED)
find_package(PkgConfig REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 REQUIRED)

if(KERF_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  include(GoogleTest)
  include(cmake/KerfTesting.cmake)
endif()

add_subdirectory(server)
add_subdirectory(mapstore)
add_subdirectory(idl)
add_subdirectory(client-sdk)
add_subdirectory(tools)
add_subdirectory(tools/testing)  # kerf_child_process: the tests' and benches' process spawner
if(KERF_BUILD_TESTS)
  add_subdirectory(tests)
endif()
if(KERF_BUILD_BENCH)
  find_package(benchmark REQUIRED)
  add_subdirectory(bench)
endif()

include(cmake/KerfInstall.cmake)
include(cmake/KerfPackage.cmake)  # make package: the .deb (docs/install.md)
