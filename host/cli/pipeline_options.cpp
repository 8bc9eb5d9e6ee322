// pipeline_options.cpp: the shared flags of the filtering subcommands and their report.
#include "cli/pipeline_options.hpp"

#include <CLI/CLI.hpp>
#include <cstdio>
#include <simfilter/error.hpp>
#include <simfilter/io.hpp>
#include <sstream>

namespace simfilter::cli {

Backend parse_backend(const std::string& name) {
  if (name == "auto") return Backend::Auto;
  if (name == "opencl") return Backend::OpenCL;
  if (name == "reference") return Backend::Reference;
  throw UsageError("unknown backend '" + name + "' (reference, opencl, auto)");
}

void FilterOptions::resolve() {
  params.backend = parse_backend(backend);
  if (orientation == "auto")
    params.orientation =
        viewpoint.empty() ? NormalOrientation::Auto : NormalOrientation::TowardsViewpoint;
  else if (orientation == "centroid")
    params.orientation = NormalOrientation::AwayFromCentroid;
  else if (orientation == "viewpoint")
    params.orientation = NormalOrientation::TowardsViewpoint;
  else if (orientation == "input")
    params.orientation = NormalOrientation::InputNormals;
  else
    throw UsageError("unknown orientation '" + orientation +
                     "' (auto, centroid, viewpoint, input)");
  if (params.orientation == NormalOrientation::TowardsViewpoint && viewpoint.size() != 3)
    throw UsageError("--orientation viewpoint needs --viewpoint X,Y,Z");
  if (viewpoint.size() == 3)
    for (int a = 0; a < 3; ++a) params.viewpoint[a] = viewpoint[a];
  if (descriptor_value == "v")
    params.descriptor_value = DescriptorValue::HeightOfV;
  else if (descriptor_value == "graph")
    params.descriptor_value = DescriptorValue::HeightOfGraph;
  else
    throw UsageError("unknown descriptor value '" + descriptor_value + "' (v, graph)");
  if (base == "auto")
    params.base = SmoothBase::Auto;
  else if (base == "mcm")
    params.base = SmoothBase::Mcm;
  else if (base == "bilateral")
    params.base = SmoothBase::Bilateral;
  else
    throw UsageError("unknown smooth base '" + base + "' (auto, mcm, bilateral)");
  if (interpolation == "gaussian")
    params.interpolation = Interpolation::NormalizedGaussian;
  else if (interpolation == "rbf")
    params.interpolation = Interpolation::RbfSolve;
  else
    throw UsageError("unknown interpolation '" + interpolation + "' (gaussian, rbf)");
  std::stringstream ss(dump);
  std::string f;
  while (std::getline(ss, f, ',')) {
    DumpFields& d = dump_fields;
    if (f == "smooth")
      d.smooth = true;
    else if (f == "height")
      d.height = true;
    else if (f == "normal")
      d.normal = true;
    else if (f == "tangent")
      d.tangent = true;
    else if (f == "descriptor")
      d.descriptor = true;
    else if (f == "weight_sum")
      d.weight_sum = true;
    else if (f == "candidates")
      d.candidates = true;
    else if (f == "all")
      d.smooth = d.height = d.normal = d.tangent = d.descriptor = d.weight_sum = d.candidates =
          true;
    else if (!f.empty())
      throw UsageError("unknown --dump field '" + f +
                       "' (smooth, height, normal, tangent, descriptor, weight_sum, "
                       "candidates, all)");
  }
}

void add_common_options(CLI::App* sub, FilterOptions& o) {
  sub->add_option("input", o.input, "Input cloud (PLY, XYZ, PCD, LAS, OFF, OBJ)")->required();
  sub->add_option("-o,--output", o.output,
                  "Output cloud (format from the extension; written to a temporary file, then "
                  "renamed; never the input)")
      ->required();
  sub->add_option("--backend", o.backend,
                  "reference (scalar CPU), opencl, or auto (OpenCL when a device is available, "
                  "else reference with a notice)")
      ->capture_default_str()
      ->check(CLI::IsMember({"reference", "opencl", "auto"}));
  sub->add_option("--device", o.params.device,
                  "OpenCL device selector (default: first GPU, else first device)");
  zero_or_one(
      sub->add_option("--opencl-tiles", o.params.opencl_tiles,
                      "OpenCL ball kernels on tiles of up to 16 points of a cell per work-item, "
                      "their sums on vector lanes (on PoCL's CPU device, 100k-point runs 1.2x "
                      "faster); 0 = one point per work-item, the same output bit for bit (worth "
                      "measuring on a GPU)"))
      ->capture_default_str();
  sub->add_option("--threads", o.params.threads, "Host threads (0 = all)")->capture_default_str();
  sub->add_option("--radius", o.params.radius,
                  "Ball radius, input length units (0 = estimated from --neighbors)")
      ->capture_default_str();
  sub->add_option("--neighbors", o.params.neighbors,
                  "Mean number of points per ball for the automatic radius")
      ->capture_default_str();
  sub->add_option("--encoding", o.encoding,
                  "Output encoding (PLY ascii | binary_little_endian | binary_big_endian; PCD "
                  "ascii | binary | binary_compressed; XYZ, OFF and OBJ ascii only; LAS none; "
                  "default: the input's if same format)");
}

void add_mcm_options(CLI::App* sub, FilterOptions& o) {
  sub->add_option("--mcm-iterations", o.params.mcm_iterations,
                  "Mean curvature motion steps giving the smooth base (projections on the "
                  "ball's regression plane)")
      ->capture_default_str();
  sub->add_flag("--mcm-inverse-density", o.params.mcm_inverse_density,
                "Weight MCM neighbours by 1 / their own ball count (uneven sampling)");
  sub->add_option("--mcm-taper", o.params.mcm_taper,
                  "MCM weights fall to 0 over this outer fraction of the ball radius, so points "
                  "on the ball's boundary enter the fit continuously (0 = uniform ball)")
      ->capture_default_str();
}

void add_descriptor_options(CLI::App* sub, FilterOptions& o) {
  add_mcm_options(sub, o);
  sub->add_option("--mcm-stop", o.params.mcm_stop,
                  "End MCM when a step moves the points (median) more than this x the step "
                  "before: shrinkage, no longer noise (0 = always --mcm-iterations steps)")
      ->capture_default_str();
  sub->add_option("--mcm-collapse", o.params.mcm_collapse,
                  "With --base auto: the bilateral base when the first pass's MCM base moved "
                  "the median point more than this x the noise estimate (MCM removed shape, "
                  "such as thin parts pulled together; 0 = off)")
      ->capture_default_str();
  sub->add_option("--output-collapse", o.params.output_collapse,
                  "With --base auto: the first pass again, and every later one, on the bilateral "
                  "base when the first pass on the MCM base moved the median point from input to "
                  "output more than this x the noise estimate (shape removed and not put back; "
                  "0 = off)")
      ->capture_default_str();
  sub->add_option("--collapse-sigma-n-scale", o.params.collapse_sigma_n_scale,
                  "Bilateral base chosen by --mcm-collapse or --output-collapse: sigma-n at most "
                  "this x the noise estimate (the thin parts MCM pulled together also read as "
                  "noise)")
      ->capture_default_str();
  sub->add_option("--sigma-scale-stopped", o.params.sigma_scale_stopped,
                  "Factor of the automatic similarity width in a pass whose MCM stopped early")
      ->capture_default_str();
  sub->add_option("--base", o.base,
                  "Smooth base: mcm (--mcm-iterations projection steps), bilateral "
                  "(--base-iterations bilateral steps; keeps walls thinner than the ball, "
                  "which MCM pulls together), or auto (mcm; bilateral in every pass when "
                  "--thin-walls finds walls thinner than the ball, or the first pass's MCM "
                  "stops early or moves the points further than noise can, --mcm-collapse, or the "
                  "first pass's output does, --output-collapse)")
      ->capture_default_str()
      ->check(CLI::IsMember({"auto", "mcm", "bilateral"}));
  sub->add_option("--base-iterations", o.params.base_iterations, "Bilateral base: bilateral steps")
      ->capture_default_str();
  sub->add_option(
         "--base-sigma-n-scale", o.params.base_sigma_n_scale,
         "Bilateral base: sigma-n = scale x the noise estimate (median residual of quadric fits "
         "over each point's 16 nearest, corrected for noise comparable to the spacing)")
      ->capture_default_str();
  sub->add_option("--base-sigma-n", o.params.base_sigma_n,
                  "Bilateral base: sigma-n, length units, e.g. 2.5 x a scanner's known noise "
                  "(standard deviation); 0 = --base-sigma-n-scale x the estimate")
      ->capture_default_str();
  sub->add_option("--grid", o.params.grid, "Descriptor size G (G x G nodes over [-r, r]^2), 2..8")
      ->capture_default_str();
  sub->add_option("--sigma", o.params.sigma,
                  "Similarity width, length units (0 = --sigma-scale x 1.4826 median |<V, n>|)")
      ->capture_default_str();
  sub->add_option("--sigma-scale", o.params.sigma_scale,
                  "Factor of the automatic similarity width (unitless); --sigma-scale-last, "
                  "--sigma-scale-bilateral and --sigma-scale-single override it for the last "
                  "pass, for bilateral-base passes and for one-pass runs")
      ->capture_default_str();
  sub->add_option(
         "--sigma-scale-last", o.params.sigma_scale_last,
         "Factor of the automatic similarity width in the last pass when --passes > 1 (0 = "
         "--sigma-scale)")
      ->capture_default_str();
  sub->add_option("--sigma-scale-single", o.params.sigma_scale_single,
                  "Factor of the automatic similarity width in a run with --passes 1 (0 = "
                  "--sigma-scale)")
      ->capture_default_str();
  sub->add_option("--sigma-scale-bilateral", o.params.sigma_scale_bilateral,
                  "Factor of the automatic similarity width in a pass on the bilateral base, "
                  "unless it is the last of several (0 = --sigma-scale)")
      ->capture_default_str();
  sub->add_option("--featureless-sigma-scale", o.params.featureless_sigma_scale,
                  "Automatic similarity width on a cloud without features (no edges, steps, "
                  "grooves or thin parts: --featureless-share): every pass's factor at least "
                  "this (0 = off)")
      ->capture_default_str();
  sub->add_option("--featureless-share", o.params.featureless_share,
                  "A cloud has no features when fewer than this share of its balls of 3 radii "
                  "misfit a quadric height field (1.15 x the median residual)")
      ->capture_default_str();
  sub->add_option("--self-weight", o.params.self_weight,
                  "Similarity weight of a point itself: this x the largest weight of its other "
                  "candidates (non-local means); 0 = 1 (exp(0), as the paper)")
      ->capture_default_str();
  sub->add_option("--search", o.params.search,
                  "Candidate block half-width in octree cells (1 = the 27-cell block)")
      ->capture_default_str();
  sub->add_option("--cell-scale", o.params.cell_scale,
                  "Octree cell edge in radii (>= 1; with --search, the candidate block's size; "
                  "0 = 1.6 on a cloud whose bounding-box diagonal spans 50 radii or more, else "
                  "1.2)")
      ->capture_default_str();
  sub->add_option("--descriptor-value", o.descriptor_value,
                  "What the descriptor samples: v (height of the high-frequency field V) or "
                  "graph (height of the noisy point over the tangent plane)")
      ->capture_default_str()
      ->check(CLI::IsMember({"v", "graph"}));
  sub->add_option("--interpolation", o.interpolation,
                  "Samples to grid nodes: gaussian (normalised Gaussian) or rbf (Gaussian RBF "
                  "solve with a ridge on the nearest --rbf-samples samples)")
      ->capture_default_str()
      ->check(CLI::IsMember({"gaussian", "rbf"}));
  sub->add_option("--rbf-width", o.params.rbf_width,
                  "Interpolation kernel width, in grid spacings (2r / G)")
      ->capture_default_str();
  sub->add_option("--rbf-samples", o.params.rbf_samples, "rbf: nearest samples used, 4..64")
      ->capture_default_str();
  sub->add_option("--rbf-ridge", o.params.rbf_ridge,
                  "rbf: ridge added to the kernel matrix diagonal (unitless)")
      ->capture_default_str();
  sub->add_option("--frame-gap", o.params.frame_gap,
                  "Frames with a normal-covariance eigen-gap below this use a fixed tangent "
                  "(unitless)")
      ->capture_default_str();
  sub->add_option("--orientation", o.orientation,
                  "Normal orientation: auto (input nx,ny,nz if present, else centroid; "
                  "viewpoint if --viewpoint is given), centroid (away from the centroid), "
                  "viewpoint, input")
      ->capture_default_str()
      ->check(CLI::IsMember({"auto", "centroid", "viewpoint", "input"}));
  sub->add_option("--viewpoint", o.viewpoint,
                  "Viewpoint X,Y,Z in absolute input coordinates (normals point towards it)")
      ->expected(3)
      ->delimiter(',');
}

void print_report(const CliContext& ctx, const DenoiseReport& rep, const Summary& extra,
                  const std::string& command) {
  if (!rep.notice.empty()) ctx.info(rep.notice);
  for (const auto& st : rep.stages)
    if (st.name == "compile" && st.seconds > 2.0) {
      // A first run on a device compiles the kernels; say so, or it reads as a slow filter.
      char line[256];
      std::snprintf(line, sizeof line,
                    "compiling the OpenCL kernels took %.1f s (a first run on this device or "
                    "driver, or new --grid / --interpolation / --self-weight values; the driver "
                    "caches them for later runs)",
                    st.seconds);
      ctx.info(line);
    }
  // Points whose ball holds fewer than 4 points keep their input position (denoise moves some
  // onto their neighbours' plane). One radius cannot suit a cloud whose density varies many
  // times over (a rotating scanner's rings, a depth camera's far field); say so rather than
  // return a mostly unfiltered cloud in silence. Bench scans leave at most 5.7 % unchanged
  // (the RGB-D milk frame), an indoor ring scan 78 %.
  constexpr double kUnchangedWarnShare = 0.10;
  const std::size_t valid = rep.points - std::min(rep.points, rep.invalid);
  const std::size_t left = rep.isolated - std::min(rep.isolated, rep.reached);  // reached: denoise
  if (valid > 0 && left > kUnchangedWarnShare * valid) {
    char line[512];
    std::snprintf(line, sizeof line,
                  "%.1f %% of the valid points (%zu of %zu) have fewer than 4 points within the "
                  "radius (%.6g) and were left where they were: the density varies more than one "
                  "radius suits. A larger --radius (or --neighbors, the average ball's count) "
                  "reaches more of them, at more cost where the cloud is dense.",
                  100.0 * left / valid, left, valid, rep.radius);
    ctx.warn(line);
  }
  Summary s = extra;
  s.add("command", "command", command);
  s.add("backend", "backend", rep.backend);
  if (!rep.device.empty()) s.add("device", "device", rep.device);
  s.add("points", "points", static_cast<std::uint64_t>(rep.points));
  s.add("invalid", "invalid (untouched)", static_cast<std::uint64_t>(rep.invalid));
  s.add("isolated", "isolated (< 4 in ball)", static_cast<std::uint64_t>(rep.isolated));
  if (command == "denoise")
    s.add("reached", "isolated moved onto their neighbours' plane",
          static_cast<std::uint64_t>(rep.reached));
  s.add("degenerate", "degenerate frames", static_cast<std::uint64_t>(rep.degenerate));
  s.add("radius", "radius", rep.radius, "(length)");
  if (rep.neighbors > 0)
    s.add("neighbors", "radius sized for", static_cast<std::uint64_t>(rep.neighbors),
          "(points per ball)");
  if (rep.neighbors_tried > 0)
    s.add("neighbors_tried", "larger ball tried, left the MCM base",
          static_cast<std::uint64_t>(rep.neighbors_tried), "(points per ball)");
  if (rep.cell_scale > 0) s.add("cell_scale", "octree cell edge", rep.cell_scale, "(radii)");
  s.add("sigma", "sigma", rep.sigma, "(length)");
  if (!rep.base.empty()) {
    s.add("base", "smooth base", rep.base);
    s.add("base_reason", "why that base", rep.base_reason);
  }
  if (rep.base_sigma_n > 0)
    s.add("base_sigma_n", "bilateral base sigma_n", rep.base_sigma_n, "(length)");
  if (rep.noise > 0) s.add("noise", "input noise (estimated)", rep.noise, "(length)");
  if (rep.mcm_collapse_reading > 0)
    s.add("mcm_collapse_reading", "MCM base's median move / noise", rep.mcm_collapse_reading,
          "(x; --mcm-collapse compares)");
  if (rep.output_collapse_reading > 0)
    s.add("output_collapse_reading", "first pass's median move / noise",
          rep.output_collapse_reading, "(x; --output-collapse compares)");
  if (rep.feature_share >= 0)
    s.add("feature_share", "balls misfitting a quadric", rep.feature_share,
          "(share; --featureless-share compares)");
  if (command == "denoise") {
    s.add("thin_walls", "balls holding two sheets", rep.thin_walls, "(share)");
    s.add("wall_gap", "thin walls' gap (0 = none)", rep.wall_gap, "(length)");
    s.add("sides", "sides kept apart", rep.sides ? "yes" : "no");
    if (rep.sides) s.add("sides_from", "sides read from", rep.sides_from);
    if (rep.visibility >= 0)
      s.add("visibility", "points seen from one side", rep.visibility,
            "(median decisiveness; sides from visibility at 0.6 and over)");
    if (rep.sides_agreement >= 0)
      s.add("sides_agreement", "input normals agreeing with their ball", rep.sides_agreement,
            "(share; under 0.5: random signs, sides off)");
    if (rep.sides_opposite >= 0)
      s.add("sides_opposite", "balls holding both sides by input normals", rep.sides_opposite,
            "(share)");
  }
  s.add("octree_level", "octree level", static_cast<std::uint64_t>(rep.octree_level));
  if (rep.passes > 0) {
    s.add("passes", "passes run", static_cast<std::uint64_t>(rep.passes));
    std::string steps;
    for (int t : rep.mcm_steps) steps += (steps.empty() ? "" : ",") + std::to_string(t);
    s.add("mcm_steps", "MCM steps per pass", steps);
  }
  std::string text;
  JsonWriter j;
  j.begin_array();
  for (const auto& st : rep.stages) {
    if (!text.empty()) text += "\n";
    text += st.name + ": " + fmt_short(st.seconds, 4) + " s";
    if (st.device_seconds > 0) text += " (device " + fmt_short(st.device_seconds, 4) + " s)";
    j.begin_object()
        .key("name")
        .value(st.name)
        .key("seconds")
        .value(st.seconds)
        .key("device_seconds")
        .value(st.device_seconds)
        .end_object();
  }
  j.end_array();
  s.add_raw("stages", "time per stage", text.empty() ? "-" : text, j.str());
  s.add("total_seconds", "total", rep.total_seconds, "s");
  if (ctx.json)
    std::printf("%s\n", s.json().c_str());
  else
    s.print_text(stdout);
}

PointCloud read_input(const FilterOptions& o) {
  return read_cloud(o.input);
}

void write_output(const CliContext& ctx, const FilterOptions& o, const PointCloud& cloud) {
  WriteOptions wo;
  wo.encoding = o.encoding;
  wo.input_path = o.input;
  print_dropped(ctx, write_cloud(o.output, cloud, wo));
}

Summary io_summary(const FilterOptions& o) {
  Summary s;
  s.add("input", "input", o.input);
  s.add("output", "output", o.output);
  return s;
}

}  // namespace simfilter::cli
