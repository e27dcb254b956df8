find_package(benchmark REQUIRED)
chronoscan_executable(chronoscan-bench SOURCES bench_sync.cpp
                      DEPS chronoscan::sync benchmark::benchmark)
chronoscan_executable(chronoscan-bench-cloud SOURCES bench_cloud.cpp
                      DEPS chronoscan::cloud benchmark::benchmark)
chronoscan_executable(chronoscan-bench-depth SOURCES bench_depth.cpp
                      DEPS chronoscan::depth benchmark::benchmark)
chronoscan_executable(chronoscan-bench-laser SOURCES bench_laser.cpp
                      DEPS chronoscan::laser benchmark::benchmark)
if(TARGET chronoscan_net)
  chronoscan_executable(chronoscan-bench-net SOURCES bench_net.cpp
                        DEPS chronoscan::net benchmark::benchmark)
endif()
