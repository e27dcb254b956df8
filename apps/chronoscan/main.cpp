// chronoscan: precision timing and measurement for robot perception.
#include <CLI/CLI.hpp>
#include <cstdio>
#include <exception>
#include <string>

#include "calib_commands.hpp"
#include "cli_util.hpp"
#include "cloud_commands.hpp"
#include "demo.hpp"
#include "depth_commands.hpp"
#include "flood_command.hpp"
#include "impair_command.hpp"
#include "laser_commands.hpp"
#include "net_commands.hpp"
#include "outage_command.hpp"
#include "sync_commands.hpp"

#ifndef CHRONOSCAN_VERSION
#define CHRONOSCAN_VERSION "0.0.0"
#endif

int main(int argc, char** argv) {
  CLI::App app{
      "chronoscan - precision timing and measurement for inference with laser and vision\n"
      "(an implementation of A. Harrison's 2010 Oxford thesis)"};
  app.require_subcommand(1);
  // Every flag is bound to a library Options field: --help shows that field's default (the
  // one place it is written); subcommands inherit this setting.
  app.option_defaults()->always_capture_default();
  app.set_version_flag("--version", std::string("chronoscan ") + CHRONOSCAN_VERSION);
  app.footer(
      "Examples:\n"
      "  chronoscan demo\n"
      "  chronoscan sync simulate --runs 3000 --seconds 60 --rate 10 --json mc.json\n"
      "  chronoscan sync replay exchanges.csv --estimator ticsync+ --out estimates.csv\n"
      "  chronoscan sync bounds --weibull-k 2.52 --weibull-lambda 0.00035 --rate 5 --confidence "
      "0.95\n"
      "  chronoscan cloud normals scan.ply -o normals.ply --adaptive --orient mst+viewpoints\n"
      "  chronoscan cloud mesh scan.ply -o mesh.ply --png mesh.png\n"
      "  chronoscan depth densify --image img.png --sparse laser.csv --method mrf2 -o dense.pfm\n"
      "  chronoscan laser simulate --scene room --timing-offset-ms 27 --out cap\n"
      "  chronoscan laser calibrate-timing cap --json cal.json\n"
      "Run 'chronoscan <command> --help' for more.");
  chronoscan::cli::add_sync_commands(app);
  CLI::App* sync = app.get_subcommand("sync");
  chronoscan::cli::add_net_commands(*sync);
  chronoscan::cli::add_outage_command(*sync);
  chronoscan::cli::add_impair_command(*sync);
  chronoscan::cli::add_flood_command(*sync);
  chronoscan::cli::add_cloud_commands(app);
  chronoscan::cli::add_depth_commands(app);
  chronoscan::cli::add_laser_commands(app);
  chronoscan::cli::add_calib_commands(app);
  chronoscan::cli::add_demo_command(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    app.exit(e);
    return 2;
  } catch (const chronoscan::cli::Error& e) {
    std::fprintf(stderr, "chronoscan: error: %s\n", e.what());
    return 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "chronoscan: error: %s\n", e.what());
    return 1;
  }
  return 0;
}
