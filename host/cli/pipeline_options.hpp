// pipeline_options.hpp: options and report printing shared by denoise, smooth, bilateral and
// similarity (one definition of each flag, its unit and its default).
#pragma once
#include <simfilter/denoise.hpp>
#include <string>
#include <vector>

#include "cli/cli_common.hpp"

namespace CLI {
class App;
}  // namespace CLI

namespace simfilter::cli {

/// Command-line form of the filter's parameters; strings resolved by resolve().
struct FilterOptions {
  std::string input, output;
  DenoiseParams params;
  std::string backend = "auto";
  std::string orientation = "auto";
  std::string descriptor_value = "v";
  std::string interpolation = "gaussian";
  std::string base = "auto";
  std::vector<double> viewpoint;
  std::string dump;
  std::string encoding;
  DumpFields dump_fields;

  /// Turn the string options into params fields; throws UsageError.
  void resolve();
};

/// Input, -o, --backend, --device, --threads, --radius, --neighbors.
void add_common_options(CLI::App* sub, FilterOptions& o);
/// --mcm-iterations, --mcm-inverse-density.
void add_mcm_options(CLI::App* sub, FilterOptions& o);
/// Normals, frames, descriptors and similarity width (everything denoise and similarity share).
void add_descriptor_options(CLI::App* sub, FilterOptions& o);

Backend parse_backend(const std::string& name);

/// Print the run's report: aligned text, or one JSON object with --json. `extra` goes first.
void print_report(const CliContext& ctx, const DenoiseReport& rep, const Summary& extra,
                  const std::string& command);

/// Read the input (IoError on failure).
PointCloud read_input(const FilterOptions& o);
/// Write the output atomically, refusing to overwrite the input; prints what was dropped.
void write_output(const CliContext& ctx, const FilterOptions& o, const PointCloud& cloud);

/// Run `filter` with the progress display handed to the library through `progress`; the
/// display ends before the result is returned, so the report prints after it.
template <class Filter>
auto run_with_progress(const CliContext& ctx, ProgressFn& progress, Filter&& filter) {
  Progress prog(ctx);
  progress = prog.callback();
  return filter();
}

/// The report lines every filtering command starts with: its input and output paths.
Summary io_summary(const FilterOptions& o);

}  // namespace simfilter::cli
