// cmd_bilateral.cpp: `simfilter bilateral IN -o OUT`: the bilateral baseline on ball
// neighbourhoods.
#include <CLI/CLI.hpp>
#include <memory>

#include "cli/commands.hpp"
#include "cli/pipeline_options.hpp"

namespace simfilter::cli {

namespace {
struct BilateralOptions {
  FilterOptions f;
  BilateralParams b;
};

void run_bilateral(BilateralOptions& o, CliContext& ctx) {
  o.f.resolve();
  o.b.backend = o.f.params.backend;
  o.b.device = o.f.params.device;
  o.b.opencl_tiles = o.f.params.opencl_tiles;
  o.b.threads = o.f.params.threads;
  o.b.radius = o.f.params.radius;
  o.b.neighbors = o.f.params.neighbors;
  PointCloud cloud = read_input(o.f);
  const DenoiseReport rep =
      run_with_progress(ctx, o.b.progress, [&] { return bilateral(cloud, o.b); });
  write_output(ctx, o.f, cloud);
  Summary s = io_summary(o.f);
  s.add("iterations", "iterations", static_cast<std::uint64_t>(o.b.iterations));
  print_report(ctx, rep, s, "bilateral");  // "sigma" is sigma_n
}
}  // namespace

void register_bilateral(CLI::App& app, CliContext& ctx) {
  auto* sub = app.add_subcommand(
      "bilateral",
      "Bilateral filter on ball neighbourhoods (Fleishman et al. 2003): moves each point along "
      "its PCA normal by the weighted mean normal offset of its neighbours");
  auto o = std::make_shared<BilateralOptions>();
  add_common_options(sub, o->f);
  sub->add_option("--sigma-d", o->b.sigma_d, "Spatial width, length units (0 = radius / 2)")
      ->capture_default_str();
  sub->add_option("--sigma-n", o->b.sigma_n,
                  "Normal-offset width, length units (0 = --sigma-n-scale x noise estimate: "
                  "1.4826 median distance to the ball's regression plane)")
      ->capture_default_str();
  sub->add_option("--sigma-n-scale", o->b.sigma_n_scale,
                  "Factor of the automatic normal-offset width (unitless)")
      ->capture_default_str();
  sub->add_option("--iterations", o->b.iterations, "Bilateral steps (octree rebuilt between)")
      ->capture_default_str();
  sub->footer(exit_code_help());
  sub->callback([o, &ctx] { run_bilateral(*o, ctx); });
}

}  // namespace simfilter::cli
