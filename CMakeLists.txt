cmake_minimum_required(VERSION 3.21)
project(chronoscan VERSION 0.1.0 DESCRIPTION "Precision timing and measurement for robot perception"
        LANGUAGES CXX)

include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

option(CHRONOSCAN_BUILD_APPS "Build the chronoscan CLI" ON)
option(CHRONOSCAN_BUILD_TESTS "Build the GoogleTest suites" ON)
option(CHRONOSCAN_BUILD_BENCH "Build the Google Benchmark suite" ON)
option(CHRONOSCAN_BUILD_FUZZ "Build libFuzzer targets (needs clang)" OFF)
set(CHRONOSCAN_SANITIZE "" CACHE STRING "Sanitizers for project targets, e.g. address,undefined")

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

list(APPEND CMAKE_MODULE_PATH ${PROJECT_SOURCE_DIR}/cmake)
include(ChronoscanTargets)

add_subdirectory(src)
if(CHRONOSCAN_BUILD_APPS)
  add_subdirectory(apps)
endif()
if(CHRONOSCAN_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(CHRONOSCAN_BUILD_BENCH)
  add_subdirectory(bench)
  add_subdirectory(bench/peers/depth)  # OpenCV peers of chronoscan::depth, if OpenCV is found
  add_subdirectory(bench/peers/icp)  # Open3D ICP peers of the motion correction, if found
endif()
if(CHRONOSCAN_BUILD_FUZZ)
  add_subdirectory(fuzz)
endif()

# What `chronoscan demo` runs: the CLI and, when OpenCV's contrib modules were found, the
# OpenCV peers of stage 4 (scripts/quickstart.sh demo builds this target).
if(TARGET chronoscan)
  add_custom_target(chronoscan-demo-programs)
  add_dependencies(chronoscan-demo-programs chronoscan)
  if(TARGET chronoscan-depth-peers)
    add_dependencies(chronoscan-demo-programs chronoscan-depth-peers)
  endif()
  if(TARGET chronoscan-icp-peers)
    add_dependencies(chronoscan-demo-programs chronoscan-icp-peers)
  endif()
endif()

# ---- install and package export -------------------------------------------------
install(DIRECTORY include/chronoscan DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(EXPORT chronoscanTargets NAMESPACE chronoscan::
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/chronoscan)
configure_package_config_file(cmake/chronoscanConfig.cmake.in
  ${PROJECT_BINARY_DIR}/chronoscanConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/chronoscan)
write_basic_package_version_file(${PROJECT_BINARY_DIR}/chronoscanConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/chronoscanConfig.cmake
              ${PROJECT_BINARY_DIR}/chronoscanConfigVersion.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/chronoscan)
