// cmd_denoise.cpp: `simfilter denoise IN -o OUT`: the similarity-based filter (Digne 2012).
#include <CLI/CLI.hpp>
#include <memory>
#include <simfilter/error.hpp>

#include "cli/commands.hpp"
#include "cli/pipeline_options.hpp"

namespace simfilter::cli {

namespace {
void run_denoise(FilterOptions& o, CliContext& ctx) {
  o.resolve();
  PointCloud cloud = read_input(o);
  const DenoiseReport rep = run_with_progress(
      ctx, o.params.progress, [&] { return denoise(cloud, o.params, o.dump_fields); });
  write_output(ctx, o, cloud);
  print_report(ctx, rep, io_summary(o), "denoise");
}
}  // namespace

void register_denoise(CLI::App& app, CliContext& ctx) {
  auto* sub = app.add_subcommand(
      "denoise",
      "Denoise a cloud with the similarity-based filter: MCM smooth base, local frames, "
      "height descriptors, similarity-weighted heights (count, order, properties kept)");
  auto o = std::make_shared<FilterOptions>();
  add_common_options(sub, *o);
  add_descriptor_options(sub, *o);
  sub->add_option("--neighbors-noisy", o->params.neighbors_noisy,
                  "Automatic radius on a noisy cloud (noise estimate over --noisy-ball-pivot x "
                  "the --neighbors radius): a ball of up to this many points, kept when its run "
                  "stays on the MCM base, else the --neighbors run; a trial given up costs up "
                  "to one pass more (0 = off; 45: bench/quality, \"The noisy ball\")")
      ->capture_default_str();
  sub->add_option("--noisy-ball-pivot", o->params.noisy_ball_pivot,
                  "With --neighbors-noisy: the ball grows as (noise / radius / this)^2")
      ->capture_default_str();
  sub->add_option("--passes", o->params.passes,
                  "Whole-filter passes (each on the previous output, sigma re-estimated; 1 pass "
                  "uses --sigma-scale-single; --noisy-extra-pass may add one)")
      ->capture_default_str();
  sub->add_option(
         "--noisy-extra-pass", o->params.noisy_extra_pass,
         "With --passes 2 or more on the bilateral base: one pass more when the noise "
         "estimate exceeds this x the radius (sparse, noisy clouds; not where thin walls or a "
         "collapse check chose that base; 0 = never)")
      ->capture_default_str();
  zero_or_one(
      sub->add_option("--reach-isolated", o->params.reach_isolated,
                      "Move each isolated point (fewer than 4 in its ball, which the stages leave "
                      "where it is) onto the plane of its 16 nearest filtered points when that "
                      "plane lies within 2 radii and 8 x the noise estimate; 0 = leave them"))
      ->capture_default_str();
  zero_or_one(
      sub->add_option("--thin-walls", o->params.thin_walls,
                      "Look for walls thinner than the ball (over 10 % of the balls hold two "
                      "separated sheets); where found, --base auto is bilateral, and the bilateral "
                      "base's automatic width stays under a third of the sheets' gap; 0 = do not "
                      "look"))
      ->capture_default_str();
  zero_or_one(
      sub->add_option("--separate-sides", o->params.separate_sides,
                      "With input normals (nx, ny, nz) orienting the normals: the bilateral base "
                      "leaves out the neighbours whose input normal points against the point's "
                      "own, so both sides of a part thinner than the ball stay apart (not for a "
                      "point whose normal disagrees with most of its ball, nor when the normals' "
                      "signs look random); 0 = off"))
      ->capture_default_str();
  zero_or_one(
      sub->add_option("--visibility-sides", o->params.visibility_sides,
                      "With --separate-sides, on bare points: the bilateral base reads each "
                      "point's side from outside (its ball's normal signed towards the views "
                      "that see it) and keeps the sides apart, where the cloud reads as closed "
                      "(report visibility >= 0.6; open scans are seen from both sides); 0 = off, "
                      "also for a closed part with an open sheet beside it (a ground plane), "
                      "whose sides would follow its noise"))
      ->capture_default_str();
  sub->add_option("--dump", o->dump,
                  "Per-point fields added to the output, comma separated: smooth, height, "
                  "normal, tangent, descriptor, weight_sum, candidates, all");
  sub->footer(exit_code_help());
  sub->callback([o, &ctx] { run_denoise(*o, ctx); });
}

}  // namespace simfilter::cli
