# One library per module; the sync core needs nothing but the standard library.
file(GLOB CHRONOSCAN_SYNC_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/sync/*.cpp)
chronoscan_library(sync SOURCES ${CHRONOSCAN_SYNC_SOURCES})

# Shared utilities (atomic file output, the thread pool, text and number parsing, parameter
# files, child processes, the log/progress sink): standard library and POSIX only, with
# nlohmann_json (header-only) privately for parameter files.
find_package(Threads REQUIRED)
find_package(nlohmann_json REQUIRED)
file(GLOB CHRONOSCAN_COMMON_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/common/*.cpp)
chronoscan_library(common SOURCES ${CHRONOSCAN_COMMON_SOURCES}
                   PRIVATE_DEPS Threads::Threads nlohmann_json::nlohmann_json)

# The network time service: sockets, packets, server, client daemon, application library.
find_package(OpenSSL REQUIRED)
find_package(Threads REQUIRED)
find_package(fmt REQUIRED)
file(GLOB CHRONOSCAN_NET_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/net/*.cpp)
if(CHRONOSCAN_NET_SOURCES)
  chronoscan_library(net SOURCES ${CHRONOSCAN_NET_SOURCES}
                     DEPS chronoscan::sync chronoscan::common
                     PRIVATE_DEPS OpenSSL::Crypto Threads::Threads fmt::fmt
                                  nlohmann_json::nlohmann_json)
endif()

# Point clouds and surface reconstruction (thesis ch. 2): Eigen in the public headers,
# nanoflann's kd-tree inside; fmt and nlohmann_json (header-only) privately for the
# evaluation's table and JSON text.
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(nanoflann REQUIRED)
find_package(fmt REQUIRED)
file(GLOB CHRONOSCAN_CLOUD_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cloud/*.cpp)
chronoscan_library(cloud SOURCES ${CHRONOSCAN_CLOUD_SOURCES}
                   DEPS Eigen3::Eigen chronoscan::common
                   PRIVATE_DEPS nanoflann::nanoflann Threads::Threads fmt::fmt
                                nlohmann_json::nlohmann_json)

# Dense range from sparse laser and an image (thesis ch. 5): Eigen's sparse Cholesky, or
# SuiteSparse CHOLMOD when found (Debian: libsuitesparse-dev); the cloud module's kd-tree;
# CGAL's Delaunay triangulation and natural-neighbour coordinates (header-only, with GMP and
# MPFR; Debian: libcgal-dev) for bilinear/mli/lic/plic.
find_library(CHRONOSCAN_CHOLMOD_LIBRARY cholmod)
find_path(CHRONOSCAN_CHOLMOD_INCLUDE cholmod.h PATH_SUFFIXES suitesparse)
file(GLOB CHRONOSCAN_DEPTH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/depth/*.cpp)
find_package(PNG REQUIRED)
find_package(ZLIB REQUIRED)
find_package(JPEG REQUIRED)
find_package(CGAL REQUIRED)
chronoscan_library(depth SOURCES ${CHRONOSCAN_DEPTH_SOURCES}
                   DEPS Eigen3::Eigen chronoscan::cloud chronoscan::common
                   PRIVATE_DEPS Threads::Threads PNG::PNG ZLIB::ZLIB JPEG::JPEG CGAL::CGAL
                                fmt::fmt nlohmann_json::nlohmann_json)
if(CHRONOSCAN_CHOLMOD_LIBRARY AND CHRONOSCAN_CHOLMOD_INCLUDE)
  target_compile_definitions(chronoscan_depth PRIVATE CHRONOSCAN_HAVE_CHOLMOD=1)
  target_include_directories(chronoscan_depth PRIVATE ${CHRONOSCAN_CHOLMOD_INCLUDE})
  target_link_libraries(chronoscan_depth PRIVATE ${CHRONOSCAN_CHOLMOD_LIBRARY})
  message(STATUS "chronoscan depth: CHOLMOD ${CHRONOSCAN_CHOLMOD_LIBRARY}")
else()
  message(STATUS "chronoscan depth: CHOLMOD not found, Eigen's SimplicialLLT instead")
endif()

# The nodding laser (thesis ch. 3): raw log, simulator, calibrations, point generation.
# Eigen and the cloud module's PointCloud in the headers; nlohmann_json (header-only) for the
# calibration file and the reports, fmt for their text, privately.
find_package(nlohmann_json REQUIRED)
find_package(fmt REQUIRED)
file(GLOB CHRONOSCAN_LASER_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/laser/*.cpp)
chronoscan_library(laser SOURCES ${CHRONOSCAN_LASER_SOURCES}
                   DEPS Eigen3::Eigen chronoscan::cloud chronoscan::common
                   PRIVATE_DEPS Threads::Threads nlohmann_json::nlohmann_json fmt::fmt)

# The camera (thesis ch. 4): OpenCV's pinhole + distortion model, intrinsics files (OpenCV and
# ROS camera_info YAML), rectification and the camera simulator. depth's Image in the headers.
file(GLOB CHRONOSCAN_CAMERA_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/camera/*.cpp)
chronoscan_library(camera SOURCES ${CHRONOSCAN_CAMERA_SOURCES}
                   DEPS Eigen3::Eigen chronoscan::depth chronoscan::common
                   PRIVATE_DEPS Threads::Threads)

# Laser-camera calibration (thesis sec. 4.2, app. E): the truncated-pyramid target in laser
# data and images, the extrinsics, the chessboard plane method (the peer), intrinsics from
# chessboards, simulated sessions and their evaluation. Ceres (Debian: libceres-dev) for the
# Levenberg-Marquardt fits, OpenCV (libopencv-dev) for chessboards, both privately.
find_package(Ceres REQUIRED)
find_package(OpenCV REQUIRED COMPONENTS core imgproc calib3d)
file(GLOB CHRONOSCAN_CALIB_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/calib/*.cpp)
chronoscan_library(calib SOURCES ${CHRONOSCAN_CALIB_SOURCES}
                   DEPS Eigen3::Eigen chronoscan::camera chronoscan::laser chronoscan::cloud
                        chronoscan::depth chronoscan::common
                   PRIVATE_DEPS Ceres::ceres opencv_core opencv_imgproc opencv_calib3d
                                Threads::Threads nlohmann_json::nlohmann_json fmt::fmt)
target_include_directories(chronoscan_calib SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})

# Pictures for reports, the demo and the CLI: SVG line/scatter plots, a software mesh and
# point renderer (PNG via libpng). The cloud module's mesh and point types in the headers.
find_package(PNG REQUIRED)
file(GLOB CHRONOSCAN_PLOT_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/plot/*.cpp)
chronoscan_library(plot SOURCES ${CHRONOSCAN_PLOT_SOURCES}
                   DEPS chronoscan::cloud PRIVATE_DEPS PNG::PNG)

# Experiments across modules, as libraries the CLI calls: the demo's stages (each returns its
# figures and its report text; the CLI prints).
find_package(fmt REQUIRED)
file(GLOB CHRONOSCAN_EXPERIMENTS_SOURCES CONFIGURE_DEPENDS
     ${CMAKE_CURRENT_SOURCE_DIR}/experiments/*.cpp)
if(CHRONOSCAN_EXPERIMENTS_SOURCES)
  chronoscan_library(experiments SOURCES ${CHRONOSCAN_EXPERIMENTS_SOURCES}
                     DEPS chronoscan::sync chronoscan::net chronoscan::cloud chronoscan::depth
                          chronoscan::laser chronoscan::plot chronoscan::camera chronoscan::calib
                          chronoscan::common nlohmann_json::nlohmann_json
                     PRIVATE_DEPS fmt::fmt Threads::Threads)
endif()
