# chronoscan-icp-peers: Open3D's point-to-plane ICP and generalized ICP as the peers of the
# moving-platform correction (issue 16, thesis sec. 4.1). Built into <build>/bin when Open3D
# is found (Debian: libopen3d-dev), silently skipped otherwise. Independent of chronoscan:
# links Open3D only. See README.md.
#
# Added by the top-level CMakeLists.txt; also builds on its own:
#   cmake -S bench/peers/icp -B build-icp-peers -G Ninja && cmake --build build-icp-peers
if(CMAKE_SOURCE_DIR STREQUAL CMAKE_CURRENT_SOURCE_DIR)
  cmake_minimum_required(VERSION 3.21)
  project(chronoscan_icp_peers LANGUAGES CXX)
  if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
    set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
  endif()
endif()

# Debian's Open3DConfig.cmake needs Eigen3 and fmt (both chronoscan dependencies anyway);
# the library itself is one shared object that loads its own OpenMP runtime (libgomp).
find_package(Open3D CONFIG QUIET)
if(NOT Open3D_FOUND)
  message(STATUS "Open3D not found: chronoscan-icp-peers is not built")
  return()
endif()
message(STATUS "chronoscan-icp-peers: building with Open3D ${Open3D_VERSION}")

add_executable(chronoscan-icp-peers chronoscan_icp_peers.cpp)
target_compile_features(chronoscan-icp-peers PRIVATE cxx_std_17)
# The thread count is set through the OpenMP runtime Open3D already loaded (found with dlsym),
# so the peer does not link an OpenMP runtime of its own (clang's would be a second one).
target_link_libraries(chronoscan-icp-peers PRIVATE Open3D::Open3D ${CMAKE_DL_LIBS})
target_compile_options(chronoscan-icp-peers
                       PRIVATE $<$<CXX_COMPILER_ID:GNU,Clang>:-Wall -Wextra -Werror>)
set_target_properties(chronoscan-icp-peers PROPERTIES RUNTIME_OUTPUT_DIRECTORY
                                                      ${PROJECT_BINARY_DIR}/bin)

# tests/experiments/test_icp_peer.cpp runs the peer from the same bin/ (and skips without it).
if(TARGET chronoscan-tests-experiments)
  add_dependencies(chronoscan-tests-experiments chronoscan-icp-peers)
endif()
