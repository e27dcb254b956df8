find_package(CLI11 CONFIG REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(fmt REQUIRED)

# calib_commands.cpp and the calib_*_command(s).cpp it registers.
file(GLOB CHRONOSCAN_CALIB_COMMANDS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/calib_*.cpp)

# The one CLI: each <module>_commands.cpp parses flags into the library's Options, calls the
# library and prints (docs/architecture.md).
chronoscan_executable(chronoscan
  SOURCES main.cpp cli_util.cpp cli_params.cpp demo.cpp sync_commands.cpp net_commands.cpp
          impair_command.cpp flood_command.cpp outage_command.cpp cloud_commands.cpp
          depth_commands.cpp laser_commands.cpp laser_motion_commands.cpp
          ${CHRONOSCAN_CALIB_COMMANDS}
  DEPS chronoscan::experiments chronoscan::sync chronoscan::net chronoscan::common
       chronoscan::plot chronoscan::cloud chronoscan::depth chronoscan::laser chronoscan::camera
       chronoscan::calib CLI11::CLI11
       nlohmann_json::nlohmann_json fmt::fmt)
target_compile_definitions(chronoscan PRIVATE CHRONOSCAN_VERSION="${PROJECT_VERSION}")
install(TARGETS chronoscan RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
