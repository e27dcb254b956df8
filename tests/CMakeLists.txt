find_package(GTest REQUIRED)
find_package(JPEG REQUIRED)
include(GoogleTest)

# One GoogleTest executable per module: tests/<module>/*.cpp -> build/bin/chronoscan-tests-<module>
function(chronoscan_module_tests module)
  file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${module}/*.cpp)
  if(NOT sources)
    return()
  endif()
  chronoscan_executable(chronoscan-tests-${module} SOURCES ${sources}
                        DEPS chronoscan::${module} GTest::gtest GTest::gtest_main ${ARGN})
  target_include_directories(chronoscan-tests-${module} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  gtest_discover_tests(chronoscan-tests-${module} DISCOVERY_TIMEOUT 60
                       PROPERTIES LABELS ${module})
endfunction()

chronoscan_module_tests(sync)
chronoscan_module_tests(common)
if(TARGET chronoscan_net)
  chronoscan_module_tests(net)
endif()
chronoscan_module_tests(cloud)
chronoscan_module_tests(depth JPEG::JPEG)  # the JPEG test encodes its inputs with libjpeg
chronoscan_module_tests(laser)
chronoscan_module_tests(plot)
# OpenCV is the camera tests' independent oracle (projectPoints, undistortPoints, remap,
# FileStorage); the camera library itself does not link it.
find_package(OpenCV REQUIRED COMPONENTS core imgproc calib3d)
chronoscan_module_tests(camera opencv_core opencv_imgproc opencv_calib3d)
if(TARGET chronoscan-tests-camera)
  target_include_directories(chronoscan-tests-camera SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
endif()
chronoscan_module_tests(calib)
if(TARGET chronoscan_experiments)
  chronoscan_module_tests(experiments)
endif()

# End-to-end tests of the CLI executable.
if(TARGET chronoscan)
  find_package(nlohmann_json REQUIRED)
  # test_cli_defaults.cpp compares `--help` defaults with the libraries' Options structs.
  file(GLOB CHRONOSCAN_CLI_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cli/*.cpp)
  chronoscan_executable(chronoscan-tests-cli SOURCES ${CHRONOSCAN_CLI_TESTS}
                        DEPS chronoscan::cloud chronoscan::depth chronoscan::laser chronoscan::net
                             chronoscan::sync chronoscan::camera chronoscan::calib
                             GTest::gtest GTest::gtest_main
                             nlohmann_json::nlohmann_json)
  target_compile_definitions(chronoscan-tests-cli PRIVATE CHRONOSCAN_CLI="$<TARGET_FILE:chronoscan>")
  target_include_directories(chronoscan-tests-cli PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  add_dependencies(chronoscan-tests-cli chronoscan)
  if(TARGET chronoscan_net)
    # Sends a datagram from any source (port 0, broadcast) through a raw socket, for the
    # server-hardening test that runs `sync serve` in a network namespace.
    chronoscan_executable(chronoscan-raw-udp-send
                          SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/support/raw_udp_send.cpp
                          DEPS chronoscan::net)
    target_include_directories(chronoscan-raw-udp-send PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
    target_compile_definitions(chronoscan-tests-cli PRIVATE
                               CHRONOSCAN_RAW_UDP_SEND="$<TARGET_FILE:chronoscan-raw-udp-send>")
    add_dependencies(chronoscan-tests-cli chronoscan-raw-udp-send)
  endif()
  gtest_discover_tests(chronoscan-tests-cli DISCOVERY_TIMEOUT 60 PROPERTIES LABELS cli)
endif()

# Install into a scratch prefix and build an example against it with find_package.
add_test(NAME install.find_package
  COMMAND ${CMAKE_COMMAND}
    -DBUILD_DIR=${PROJECT_BINARY_DIR} -DSOURCE_DIR=${CMAKE_CURRENT_SOURCE_DIR}/install
    -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/install-test -DGENERATOR=${CMAKE_GENERATOR}
    -P ${CMAKE_CURRENT_SOURCE_DIR}/install/run.cmake)
set_tests_properties(install.find_package PROPERTIES LABELS install TIMEOUT 300)

# Live tests of the time service: real processes on loopback (slow: tens of seconds).
if(TARGET chronoscan AND TARGET chronoscan_net)
  file(GLOB CHRONOSCAN_LIVE_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/live/*.cpp)
  chronoscan_executable(chronoscan-tests-live SOURCES ${CHRONOSCAN_LIVE_TESTS}
                        DEPS chronoscan::net GTest::gtest GTest::gtest_main nlohmann_json::nlohmann_json)
  target_compile_definitions(chronoscan-tests-live PRIVATE CHRONOSCAN_CLI="$<TARGET_FILE:chronoscan>")
  target_include_directories(chronoscan-tests-live PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  add_dependencies(chronoscan-tests-live chronoscan)
  # One at a time: they measure timing, and TwoThousandClients beside ImpairedPathExperiment
  # loaded both cores enough to blur the path's delays (a frequency change went undetected).
  gtest_discover_tests(chronoscan-tests-live DISCOVERY_TIMEOUT 60
                       PROPERTIES LABELS live TIMEOUT 300 RUN_SERIAL TRUE)
endif()
