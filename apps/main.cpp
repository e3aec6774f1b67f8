// SPDX-License-Identifier: GPL-3.0-or-later
// clumpkit: the command line. Thin: parse, call the libraries, report.
#include "commands.hpp"

#include "clumpkit/clump/mesh.hpp"
#include "clumpkit/dem/world.hpp"

#include <CLI/CLI.hpp>

#include <exception>
#include <iostream>

int main(int argc, char** argv) {
  CLI::App app{"clumpkit: clump-based DEM for granular aggregates"};
  app.require_subcommand(1);
  app.set_version_flag("--version", "clumpkit " CLUMPKIT_VERSION);
  for (const auto& command : clumpkit::app::kCommands) {
    CLI::App* sub = app.add_subcommand(command.name, command.summary);
    command.setup(*sub);
  }
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const clumpkit::app::ExitCode& e) {
    if (!e.message.empty()) std::cerr << "clumpkit: " << e.message << "\n";
    return e.code;
  } catch (const CLI::ParseError& e) {
    app.exit(e);
    return 2;  // usage errors are bad input, like bad files
  } catch (const clumpkit::compact::SimulationStopped& e) {
    std::cerr << "clumpkit: " << e.what() << "\n";
    return 3;
  } catch (const clumpkit::compact::InputError& e) {
    std::cerr << "clumpkit: error: " << e.what() << "\n";
    return 2;
  } catch (const clumpkit::clump::Error& e) {
    std::cerr << "clumpkit: error: " << e.what() << "\n";
    return 2;
  } catch (const clumpkit::dem::Error& e) {
    std::cerr << "clumpkit: error: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "clumpkit: failed: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
