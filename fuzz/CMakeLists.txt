# libFuzzer targets for every parser of outside input (clang only): build/bin/fuzz_*.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "CHRONOSCAN_BUILD_FUZZ needs clang (CXX=clang++)")
endif()
foreach(target fuzz_exchange_csv fuzz_estimators)
  chronoscan_executable(${target} SOURCES ${target}.cpp DEPS chronoscan::sync)
  target_link_options(${target} PRIVATE -fsanitize=fuzzer)
endforeach()
