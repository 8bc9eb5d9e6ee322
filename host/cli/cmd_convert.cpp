// cmd_convert.cpp: `simfilter convert IN OUT`: rewrite a cloud in another format or encoding.
#include <CLI/CLI.hpp>
#include <chrono>
#include <memory>
#include <simfilter/error.hpp>
#include <simfilter/io.hpp>

#include "cli/commands.hpp"

namespace simfilter::cli {

namespace {
struct ConvertOptions {
  std::string input, output;
  std::string format;         ///< for a file whose extension is not recognised
  std::string input_format;   ///< overrides the input's extension
  std::string output_format;  ///< overrides the output's extension
  std::string encoding;
  bool in_place = false;
};

void run_convert(const ConvertOptions& o, CliContext& ctx) {
  const auto t0 = std::chrono::steady_clock::now();
  // --format names the format of whichever file has no recognised extension;
  // --input-format / --output-format override the extension of one side.
  const Format both = parse_format_option(o.format, "format");
  ReadOptions ro;
  ro.format = parse_format_option(o.input_format, "input format");
  if (ro.format == Format::Unknown && format_from_extension(o.input) == Format::Unknown)
    ro.format = both;
  WriteOptions wo;
  wo.format = parse_format_option(o.output_format, "output format");
  if (wo.format == Format::Unknown && format_from_extension(o.output) == Format::Unknown)
    wo.format = both;
  wo.encoding = o.encoding;
  wo.in_place = o.in_place;
  wo.input_path = o.input;
  PointCloud c = read_cloud(o.input, ro);
  const Format target = wo.format != Format::Unknown ? wo.format : format_from_extension(o.output);
  const WriteReport rep = write_cloud(o.output, c, wo);
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  print_dropped(ctx, rep);
  if (ctx.json) {
    JsonWriter j;
    j.begin_object()
        .key("input")
        .value(o.input)
        .key("output")
        .value(o.output)
        .key("input_format")
        .value(format_name(c.meta.format))
        .key("output_format")
        .value(format_name(target))
        .key("points")
        .value(static_cast<std::uint64_t>(c.size()))
        .key("invalid_points")
        .value(static_cast<std::uint64_t>(c.count_invalid()))
        .key("dropped")
        .begin_array();
    for (const auto& d : rep.dropped) j.value(d);
    j.end_array().key("seconds").value(secs).end_object();
    std::printf("%s\n", j.str().c_str());
  } else {
    ctx.info("converted " + std::to_string(c.size()) + " points: " + o.input + " (" +
             format_name(c.meta.format) + ") -> " + o.output + " (" + format_name(target) +
             ") in " + fmt_short(secs, 3) + " s");
  }
}
}  // namespace

void register_convert(CLI::App& app, CliContext& ctx) {
  auto* sub = app.add_subcommand(
      "convert",
      "Convert a cloud between PLY, XYZ text, PCD, LAS, OFF and OBJ, keeping every value "
      "the target can hold (what it cannot is listed on stderr)");
  auto o = std::make_shared<ConvertOptions>();
  sub->add_option("input", o->input, "Input file")->required();
  sub->add_option("output", o->output, "Output file (written to a temporary file, then renamed)")
      ->required();
  sub->add_option(
      "--format", o->format,
      "Format of both files when the extensions do not say (ply, xyz, pcd, las, off, obj)");
  sub->add_option("--input-format", o->input_format,
                  "Format of the input (default: from extension)");
  sub->add_option("--output-format", o->output_format,
                  "Format of the output (default: from extension)");
  sub->add_option(
      "--encoding", o->encoding,
      "Output encoding: PLY ascii | binary_little_endian | binary_big_endian; PCD ascii | "
      "binary | binary_compressed; XYZ, OFF and OBJ ascii only; LAS none (default: the input's if "
      "same format, else binary)");
  sub->add_flag("--in-place", o->in_place, "Allow the output to be the input file");
  sub->footer(exit_code_help());
  sub->callback([o, &ctx] { run_convert(*o, ctx); });
}

}  // namespace simfilter::cli
