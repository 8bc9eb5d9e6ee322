// commands.hpp: the subcommands of the simfilter command line, one registration function each.
//
// How to add a subcommand `foo` (the pattern every cmd_*.cpp follows):
//   1. Create host/cli/cmd_foo.cpp with
//        void register_foo(CLI::App& app, CliContext& ctx) {
//          auto* sub = app.add_subcommand("foo", "One line saying what it does");
//          auto opt = std::make_shared<FooOptions>();     // must outlive parsing
//          sub->add_option("input", opt->input, "Input cloud")->required();
//          sub->add_option("--radius", opt->radius, "Ball radius, input units (0 = auto)")
//              ->capture_default_str();                   // --help shows the default
//          sub->callback([opt, &ctx] { run_foo(*opt, ctx); });
//        }
//      In run_foo throw simfilter::UsageError / IoError / ComputeError: main() turns them into
//      exit codes 2 / 3 / 4 and prints the message. Print results on stdout (a Summary:
//      text, or its JSON with ctx.json), messages with ctx.info / ctx.warn (stderr), and show
//      progress with `Progress prog(ctx); params.progress = prog.callback();`.
//   2. Declare register_foo below and add one line `register_foo(app, ctx);` in main.cpp.
#pragma once

#include "cli/cli_common.hpp"

namespace CLI {
class App;
}

namespace simfilter::cli {

void register_info(CLI::App& app, CliContext& ctx);        ///< simfilter info FILE
void register_convert(CLI::App& app, CliContext& ctx);     ///< simfilter convert IN OUT
void register_denoise(CLI::App& app, CliContext& ctx);     ///< simfilter denoise IN -o OUT
void register_devices(CLI::App& app, CliContext& ctx);     ///< simfilter devices
void register_smooth(CLI::App& app, CliContext& ctx);      ///< simfilter smooth IN -o OUT
void register_bilateral(CLI::App& app, CliContext& ctx);   ///< simfilter bilateral IN -o OUT
void register_similarity(CLI::App& app, CliContext& ctx);  ///< simfilter similarity IN --point I

}  // namespace simfilter::cli
