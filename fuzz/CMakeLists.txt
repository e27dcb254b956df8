# libFuzzer targets for every parser of outside input (clang only): build/bin/fuzz_*.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "CHRONOSCAN_BUILD_FUZZ needs clang (CXX=clang++)")
endif()
# Each entry is <target>:<module>, the library whose parser the target drives.
foreach(entry fuzz_exchange_csv:sync fuzz_estimators:sync fuzz_native_packet:net
              fuzz_ntp_packet:net fuzz_ntp_keys:net fuzz_ply:cloud fuzz_pcd:cloud fuzz_text_cloud:cloud
              fuzz_depth_inputs:depth fuzz_laser_log:laser fuzz_laser_scene:laser
              fuzz_odometry_csv:laser fuzz_scan_log_2d:laser
              fuzz_calib_target:calib
              fuzz_region_seeds:calib
              fuzz_camera_yaml:camera)
  string(REPLACE ":" ";" parts ${entry})
  list(GET parts 0 target)
  list(GET parts 1 module)
  chronoscan_executable(${target} SOURCES ${target}.cpp DEPS chronoscan::${module})
  target_link_options(${target} PRIVATE -fsanitize=fuzzer)
endforeach()
