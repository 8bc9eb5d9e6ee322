// cmd_denoise.cpp: `simfilter denoise`, reserved for the pipeline; refuses to run until then.
#include <CLI/CLI.hpp>
#include <memory>
#include <simfilter/error.hpp>

#include "cli/commands.hpp"

namespace simfilter::cli {

void register_denoise(CLI::App& app, CliContext& ctx) {
  auto* sub = app.add_subcommand("denoise", "Denoise a cloud (not built yet: refuses to run)");
  struct Opts {
    std::string input, output;
  };
  auto o = std::make_shared<Opts>();
  sub->add_option("input", o->input, "Input cloud");
  sub->add_option("-o,--output", o->output, "Output cloud");
  sub->allow_extras();
  sub->callback([&ctx] {
    (void)ctx;
    throw UsageError(
        "denoise is not built yet: the denoising pipeline has not landed; "
        "nothing was written");
  });
}

}  // namespace simfilter::cli
