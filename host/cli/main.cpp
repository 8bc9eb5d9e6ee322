// main.cpp: the simfilter command line; each subcommand lives in its own cmd_*.cpp.
#include <cstdio>

#include <CLI/CLI.hpp>

int main(int argc, char** argv) {
  CLI::App app{"simfilter: similarity-based point-cloud denoising"};
  app.set_version_flag("--version", SIMFILTER_VERSION);
  app.require_subcommand(1);
  CLI11_PARSE(app, argc, argv);
  return 0;
}
