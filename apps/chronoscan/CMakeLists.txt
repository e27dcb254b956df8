find_package(CLI11 CONFIG REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(fmt REQUIRED)
find_package(Threads REQUIRED)
find_package(PNG REQUIRED)

chronoscan_executable(chronoscan
  SOURCES main.cpp cli_util.cpp sync_commands.cpp net_commands.cpp impair_command.cpp demo.cpp
          svg_plot.cpp process.cpp live_experiment.cpp cloud_commands.cpp cloud_evaluation.cpp
          mesh_render.cpp depth_commands.cpp depth_methods.cpp depth_demo.cpp
          laser_commands.cpp laser_tools.cpp laser_demo.cpp point_render.cpp flood_command.cpp
          outage_command.cpp
  DEPS chronoscan::sync chronoscan::net chronoscan::common chronoscan::cloud chronoscan::depth chronoscan::laser CLI11::CLI11 nlohmann_json::nlohmann_json fmt::fmt
       Threads::Threads PNG::PNG)
target_compile_definitions(chronoscan PRIVATE CHRONOSCAN_VERSION="${PROJECT_VERSION}")
install(TARGETS chronoscan RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
