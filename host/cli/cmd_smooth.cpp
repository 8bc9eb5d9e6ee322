// cmd_smooth.cpp: `simfilter smooth IN -o OUT`: mean curvature motion alone (isotropic baseline).
#include <CLI/CLI.hpp>
#include <memory>

#include "cli/commands.hpp"
#include "cli/pipeline_options.hpp"

namespace simfilter::cli {

namespace {
void run_smooth(FilterOptions& o, CliContext& ctx) {
  o.resolve();
  PointCloud cloud = read_input(o);
  const DenoiseReport rep =
      run_with_progress(ctx, o.params.progress, [&] { return smooth(cloud, o.params); });
  write_output(ctx, o, cloud);
  Summary s = io_summary(o);
  s.add("mcm_iterations", "MCM iterations", static_cast<std::uint64_t>(o.params.mcm_iterations));
  print_report(ctx, rep, s, "smooth");
}
}  // namespace

void register_smooth(CLI::App& app, CliContext& ctx) {
  auto* sub = app.add_subcommand(
      "smooth",
      "Mean curvature motion alone: each step projects every point on its ball's regression "
      "plane (removes noise and features alike; the filter's smooth base)");
  auto o = std::make_shared<FilterOptions>();
  add_common_options(sub, *o);
  add_mcm_options(sub, *o);
  sub->footer(exit_code_help());
  sub->callback([o, &ctx] { run_smooth(*o, ctx); });
}

}  // namespace simfilter::cli
