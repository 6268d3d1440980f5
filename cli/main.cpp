// essgraph: the offline command-line tool. Errors go to stderr with a non-zero exit code (1: the
// operation failed, 2: the command line is wrong).
#include <CLI/CLI.hpp>
#include <cstdio>
#include <iostream>

#include "commands.h"

int main(int argc, char** argv) {
  CLI::App app{"essgraph: 4D performance datasets, essential graphs and motion synthesis"};
  app.require_subcommand(1);
  app.set_version_flag("--version", "essgraph 0.1.0");
  essgraph::cli::RegisterDatasetCommands(app);
  essgraph::cli::RegisterGraphCommands(app);
  essgraph::cli::RegisterSynthCommands(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int rc = app.exit(e);
    return rc == 0 ? 0 : 2;
  }
  return essgraph::cli::ExitCode();
}
