# Optional side-by-side benchmark of chronoscan::cloud against PCL, Open3D and CGAL
# (issue 4). Not part of the project build or its tests; see bench/peers/README.md.
#
#   cmake -S bench/peers -B build-peers -G Ninja && cmake --build build-peers
#
# chronoscan is taken from this source tree with add_subdirectory (tests, benchmarks and the
# CLI off, EXCLUDE_FROM_ALL: only chronoscan::cloud and what it needs are built, in
# build-peers/chronoscan). With -DPEERS_CHRONOSCAN_PREFIX=/some/prefix it is found with
# find_package(chronoscan) in that install prefix instead. Each peer program is built only
# if its library is found; the summary at the end of configure says which.
cmake_minimum_required(VERSION 3.21)
# C as well: VTK (which PCL's config loads) needs MPI::MPI_C, found only with C enabled.
project(chronoscan_peers LANGUAGES C CXX)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)

set(PEERS_CHRONOSCAN_PREFIX "" CACHE PATH "Install prefix of chronoscan (empty = this source tree)")
if(PEERS_CHRONOSCAN_PREFIX)
  find_package(chronoscan REQUIRED PATHS ${PEERS_CHRONOSCAN_PREFIX} NO_DEFAULT_PATH)
else()
  set(CHRONOSCAN_BUILD_APPS OFF CACHE BOOL "" FORCE)
  set(CHRONOSCAN_BUILD_TESTS OFF CACHE BOOL "" FORCE)
  set(CHRONOSCAN_BUILD_BENCH OFF CACHE BOOL "" FORCE)
  set(CHRONOSCAN_BUILD_FUZZ OFF CACHE BOOL "" FORCE)
  add_subdirectory(${CMAKE_CURRENT_SOURCE_DIR}/../.. chronoscan EXCLUDE_FROM_ALL)
endif()

set(PEERS_BUILT ours gen_scene score)
foreach(prog ours gen_scene score)
  add_executable(${prog} ${prog}.cpp)
  target_link_libraries(${prog} PRIVATE chronoscan::cloud)
endforeach()

# PCL: NormalEstimationOMP, MarchingCubesHoppe.
find_package(PCL 1.10 QUIET COMPONENTS common kdtree search features surface)
if(PCL_FOUND)
  add_executable(peer_pcl peer_pcl.cpp)
  target_include_directories(peer_pcl SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
  target_compile_definitions(peer_pcl PRIVATE ${PCL_DEFINITIONS})
  target_link_libraries(peer_pcl PRIVATE ${PCL_LIBRARIES})
  list(APPEND PEERS_BUILT "peer_pcl (PCL ${PCL_VERSION})")
else()
  message(STATUS "PCL not found: peer_pcl is not built")
endif()

# Open3D: EstimateNormals, OrientNormalsConsistentTangentPlane (OpenMP inside).
find_package(Open3D QUIET)
find_package(OpenMP QUIET COMPONENTS CXX)
if(Open3D_FOUND AND OpenMP_CXX_FOUND)
  add_executable(peer_open3d peer_open3d.cpp)
  target_link_libraries(peer_open3d PRIVATE Open3D::Open3D OpenMP::OpenMP_CXX)
  list(APPEND PEERS_BUILT "peer_open3d (Open3D ${Open3D_VERSION})")
else()
  message(STATUS "Open3D (or OpenMP) not found: peer_open3d is not built")
endif()

# CGAL: pca_estimate_normals (parallel with TBB if found), mst_orient_normals.
find_package(CGAL QUIET)
if(CGAL_FOUND)
  find_package(Eigen3 3.3 REQUIRED NO_MODULE)
  add_executable(peer_cgal peer_cgal.cpp)
  target_link_libraries(peer_cgal PRIVATE CGAL::CGAL Eigen3::Eigen)
  target_compile_definitions(peer_cgal PRIVATE CGAL_EIGEN3_ENABLED)
  set(cgal_note "")
  find_package(TBB QUIET)
  if(TBB_FOUND)
    # CGAL 5.5's config puts its directory on CMAKE_MODULE_PATH only in the scope that found
    # it first (here: chronoscan's src/, through add_subdirectory), so include it by path.
    if(EXISTS "${CGAL_DIR}/CGAL_TBB_support.cmake")
      include("${CGAL_DIR}/CGAL_TBB_support.cmake")
    else()
      include(CGAL_TBB_support OPTIONAL)
    endif()
    if(TARGET CGAL::TBB_support)
      target_link_libraries(peer_cgal PRIVATE CGAL::TBB_support)
      set(cgal_note ", TBB")
    endif()
  endif()
  list(APPEND PEERS_BUILT "peer_cgal (CGAL ${CGAL_VERSION}${cgal_note})")
else()
  message(STATUS "CGAL not found: peer_cgal is not built")
endif()

string(REPLACE ";" ", " peers_built "${PEERS_BUILT}")
message(STATUS "chronoscan peers: building ${peers_built}")
