# Builds data/mrpt_scans (the MRPT rawlog converter, ../mrpt_scans.cpp) against the installed
# MRPT (Debian: libmrpt-obs-dev), standalone: it does not link chronoscan. data/fetch.sh
# configures and builds it under <cache>/build-mrpt and copies it to <cache>/bin/.
# Debian's MRPT 2.5 ships CMake package files (mrpt-obs-config.cmake), not pkg-config ones.
cmake_minimum_required(VERSION 3.16)
project(chronoscan_mrpt_scans CXX)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
set(CMAKE_CXX_FLAGS_RELEASE "-O2")
find_package(mrpt-obs REQUIRED)
add_executable(mrpt_scans ../mrpt_scans.cpp)
target_link_libraries(mrpt_scans PRIVATE mrpt::obs)
