// cmd_similarity.cpp: `simfilter similarity IN --point I -o OUT`: every point's similarity to
// point I (paper Fig. 6), as a `similarity` property and as red (similar) to blue colours.
#include <CLI/CLI.hpp>
#include <cmath>
#include <cstring>
#include <memory>

#include "cli/commands.hpp"
#include "cli/pipeline_options.hpp"

namespace simfilter::cli {

namespace {
struct SimilarityOptions {
  FilterOptions f;
  std::size_t point = 0;
};

void set_attribute(PointCloud& c, const std::string& name, ScalarType type,
                   const std::vector<float>& v, double scale) {
  Attribute a;
  a.name = name;
  a.type = type;
  a.bytes.resize(c.size() * scalar_size(type));
  for (std::size_t i = 0; i < c.size(); ++i) a.set(i, scale * v[i]);
  c.put(std::move(a));
}

void run_similarity(SimilarityOptions& o, CliContext& ctx) {
  o.f.resolve();
  PointCloud cloud = read_input(o.f);
  DenoiseReport rep;
  const std::vector<float> s = run_with_progress(
      ctx, o.f.params.progress, [&] { return similarity_to(cloud, o.point, o.f.params, &rep); });
  std::vector<float> inv(s.size()), zero(s.size(), 0.f);
  for (std::size_t i = 0; i < s.size(); ++i) inv[i] = 1.f - s[i];
  set_attribute(cloud, "similarity", ScalarType::Float32, s, 1.0);
  set_attribute(cloud, "red", ScalarType::UInt8, s, 255.0);
  set_attribute(cloud, "green", ScalarType::UInt8, zero, 0.0);
  set_attribute(cloud, "blue", ScalarType::UInt8, inv, 255.0);
  write_output(ctx, o.f, cloud);
  double mean = 0.0;
  for (float v : s) mean += v;
  Summary sum = io_summary(o.f);
  sum.add("point", "reference point", static_cast<std::uint64_t>(o.point));
  sum.add("mean_similarity", "mean similarity", s.empty() ? 0.0 : mean / double(s.size()));
  print_report(ctx, rep, sum, "similarity");
}
}  // namespace

void register_similarity(CLI::App& app, CliContext& ctx) {
  auto* sub = app.add_subcommand(
      "similarity",
      "Similarity of every point to one point, exp(-d2 / sigma^2) of their descriptors, written "
      "as a `similarity` float property and red (similar) to blue uchar colours (paper Fig. 6)");
  auto o = std::make_shared<SimilarityOptions>();
  add_common_options(sub, o->f);
  at_least(
      sub->add_option("--point", o->point, "Index of the reference point (0-based, file order)"), 0)
      ->required();
  add_descriptor_options(sub, o->f);
  sub->footer(exit_code_help());
  sub->callback([o, &ctx] { run_similarity(*o, ctx); });
}

}  // namespace simfilter::cli
