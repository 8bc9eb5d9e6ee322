// cmd_info.cpp: `simfilter info FILE`: format, counts, properties, bounding box, spacing, noise.
#include <CLI/CLI.hpp>
#include <algorithm>
#include <cmath>
#include <memory>
#include <random>
#include <simfilter/error.hpp>
#include <simfilter/io.hpp>
#include <simfilter/octree.hpp>

#include "cli/commands.hpp"
#include "io/formats.hpp"

namespace simfilter::cli {

namespace {

struct InfoOptions {
  std::string input;
  std::string format;
  std::size_t sample = 2000;  ///< points sampled for the spacing estimate
};

/// Nearest distinct neighbour distance of up to `sample` points (fixed seed), on a uniform grid
/// of about two points per cell over the distinct finite points. Returns {mean, median}.
std::pair<double, double> spacing_estimate(const PointCloud& c, std::size_t sample) {
  struct P {
    float x, y, z;
    bool operator<(const P& o) const {
      return x < o.x || (x == o.x && (y < o.y || (y == o.y && z < o.z)));
    }
    bool operator==(const P& o) const { return x == o.x && y == o.y && z == o.z; }
  };
  std::vector<P> pts;
  pts.reserve(c.size());
  for (std::size_t i = 0; i < c.size(); ++i)
    if (c.valid(i)) pts.push_back({c.x[i], c.y[i], c.z[i]});
  // Exact duplicates (some scanners store points twice) would give a zero spacing.
  std::sort(pts.begin(), pts.end());
  pts.erase(std::unique(pts.begin(), pts.end()), pts.end());
  if (pts.size() < 2) return {NAN, NAN};
  float lo[3] = {INFINITY, INFINITY, INFINITY}, hi[3] = {-INFINITY, -INFINITY, -INFINITY};
  for (const P& p : pts) {
    const float v[3] = {p.x, p.y, p.z};
    for (int a = 0; a < 3; ++a) {
      lo[a] = std::min(lo[a], v[a]);
      hi[a] = std::max(hi[a], v[a]);
    }
  }
  double ext[3], vol = 1.0;
  int dims = 0;
  const double diag =
      std::sqrt(double(hi[0] - lo[0]) * (hi[0] - lo[0]) + double(hi[1] - lo[1]) * (hi[1] - lo[1]) +
                double(hi[2] - lo[2]) * (hi[2] - lo[2]));
  for (int a = 0; a < 3; ++a) {
    ext[a] = hi[a] - lo[a];
    if (ext[a] > 1e-6 * diag) {
      vol *= ext[a];
      ++dims;
    }
  }
  // Cell edge for about two points per cell in the occupied dimensions (surfaces: ~2D).
  const double h = std::max(std::pow(vol / pts.size() * 2.0, 1.0 / std::max(dims, 1)), diag * 1e-6);
  std::int64_t dim[3];
  for (int a = 0; a < 3; ++a)
    dim[a] = std::min<std::int64_t>(static_cast<std::int64_t>(ext[a] / h) + 1, 1 << 20);
  auto cell = [&](float v, int a) {
    return std::min<std::int64_t>(static_cast<std::int64_t>((v - lo[a]) / h), dim[a] - 1);
  };
  auto key = [&](std::int64_t cx, std::int64_t cy, std::int64_t cz) {
    return static_cast<std::uint64_t>((cz * dim[1] + cy) * dim[0] + cx);
  };
  std::vector<std::pair<std::uint64_t, std::uint32_t>> cells(pts.size());
  for (std::size_t k = 0; k < pts.size(); ++k)
    cells[k] = {key(cell(pts[k].x, 0), cell(pts[k].y, 1), cell(pts[k].z, 2)),
                static_cast<std::uint32_t>(k)};
  std::sort(cells.begin(), cells.end());
  std::mt19937_64 rng(0x5eed5eedULL);
  std::vector<std::uint32_t> pick(pts.size());
  for (std::size_t k = 0; k < pick.size(); ++k) pick[k] = static_cast<std::uint32_t>(k);
  if (pick.size() > sample) {
    std::shuffle(pick.begin(), pick.end(), rng);
    pick.resize(sample);
  }
  std::vector<double> d;
  d.reserve(pick.size());
  const std::int64_t max_ring = 32;  // beyond that the point is isolated: not counted
  for (auto i : pick) {
    const P& p = pts[i];
    const std::int64_t cx = cell(p.x, 0), cy = cell(p.y, 1), cz = cell(p.z, 2);
    double best = INFINITY;
    // Grow the searched block ring by ring until the best distance lies inside it.
    for (std::int64_t r = 1; r <= max_ring; ++r) {
      for (std::int64_t z = std::max<std::int64_t>(0, cz - r); z <= std::min(dim[2] - 1, cz + r);
           ++z)
        for (std::int64_t y = std::max<std::int64_t>(0, cy - r); y <= std::min(dim[1] - 1, cy + r);
             ++y)
          for (std::int64_t x = std::max<std::int64_t>(0, cx - r);
               x <= std::min(dim[0] - 1, cx + r); ++x) {
            const bool ring =
                std::abs(z - cz) == r || std::abs(y - cy) == r || std::abs(x - cx) == r;
            if (r > 1 && !ring) continue;
            const std::uint64_t k = key(x, y, z);
            auto it = std::lower_bound(cells.begin(), cells.end(), std::make_pair(k, 0u));
            for (; it != cells.end() && it->first == k; ++it) {
              const P& q = pts[it->second];
              const double dx = double(q.x) - p.x, dy = double(q.y) - p.y, dz = double(q.z) - p.z;
              const double dd = dx * dx + dy * dy + dz * dz;
              if (dd > 0 && dd < best) best = dd;
            }
          }
      if (best <= double(r) * h * double(r) * h) break;
    }
    if (std::isfinite(best)) d.push_back(std::sqrt(best));
  }
  if (d.empty()) return {NAN, NAN};
  double mean = 0;
  for (double v : d) mean += v;
  mean /= d.size();
  std::nth_element(d.begin(), d.begin() + d.size() / 2, d.end());
  return {mean, d[d.size() / 2]};
}

std::string coord_type(const PointCloud& c) {
  const FormatExtras* e = c.meta.extras.get();
  if (const auto* p = dynamic_cast<const io::PlyExtras*>(e)) {
    for (const auto& pr : p->vertex_props)
      if (pr.name == "x") return scalar_name(pr.type);
  } else if (const auto* l = dynamic_cast<const io::LasExtras*>(e)) {
    return "int32 (scale " + fmt_double(l->scale[0]) + " " + fmt_double(l->scale[1]) + " " +
           fmt_double(l->scale[2]) + ", offset " + fmt_double(l->offset[0]) + " " +
           fmt_double(l->offset[1]) + " " + fmt_double(l->offset[2]) + ")";
  } else if (const auto* d = dynamic_cast<const io::PcdExtras*>(e)) {
    for (const auto& f : d->fields)
      if (f.name == "x") return f.size == 8 ? "float64" : "float32";
  }
  return "text (read as float64)";
}

/// Format-specific lines (extra elements, organized layout, LAS header facts).
void add_extras(Summary& s, const PointCloud& c) {
  const FormatExtras* e = c.meta.extras.get();
  if (const auto* p = dynamic_cast<const io::PlyExtras*>(e)) {
    std::string t, js = "[";
    for (std::size_t i = 0; i < p->elements.size(); ++i) {
      if (i == p->vertex_index) continue;
      const auto& el = p->elements[i];
      std::string props;
      for (const auto& pr : el.props)
        props += (props.empty() ? "" : " ") + pr.name + ":" + (pr.is_list ? "list " : "") +
                 scalar_name(pr.type);
      t += (t.empty() ? "" : "\n") + el.name + " " + std::to_string(el.count) + " (" + props + ")";
      js += std::string(js.size() > 1 ? "," : "") + "{\"name\":" + JsonWriter::escape(el.name) +
            ",\"count\":" + std::to_string(el.count) + "}";
    }
    if (!t.empty()) s.add_raw("elements", "other elements", t, js + "]");
    std::size_t info = 0;
    for (const auto& l : p->header_lines) info += l.rfind("obj_info", 0) == 0 ? 1 : 0;
    if (info) s.add("obj_info_lines", "obj_info lines", static_cast<std::uint64_t>(info));
  } else if (const auto* d = dynamic_cast<const io::PcdExtras*>(e)) {
    s.add("width", "width", d->width);
    s.add("height", "height", d->height);
    s.add("organized", "organized", d->height > 1 ? "yes" : "no");
    s.add("viewpoint", "viewpoint", d->viewpoint);
  } else if (const auto* l = dynamic_cast<const io::LasExtras*>(e)) {
    s.add("las_version", "LAS version", "1." + std::to_string(l->version_minor));
    s.add("point_format", "point format", static_cast<std::uint64_t>(l->point_format));
    s.add("record_length", "record length", static_cast<std::uint64_t>(l->record_length), "bytes");
    s.add("vlr_bytes", "VLR bytes", static_cast<std::uint64_t>(l->vlrs.size()));
    s.add("evlr_bytes", "EVLR bytes", static_cast<std::uint64_t>(l->evlrs.size()));
  } else if (const auto* o = dynamic_cast<const io::OffExtras*>(e)) {
    s.add("faces", "faces",
          static_cast<std::uint64_t>(o->face_start.empty() ? 0 : o->face_start.size() - 1));
  } else if (const auto* ob = dynamic_cast<const io::ObjExtras*>(e)) {
    s.add("faces", "faces", static_cast<std::uint64_t>(ob->faces()));
    s.add("vertex_normals", "vertex normals (one 'vn' per vertex)",
          ob->vertex_normals ? "yes" : "no");
  }
}

}  // namespace

/// Every line `simfilter info` prints, in order. Add new facts here (one s.add each).
Summary info_summary(const std::string& path, const PointCloud& c, std::size_t sample) {
  Summary s;
  s.add("file", "file", path);
  s.add("format", "format", format_name(c.meta.format));
  s.add("encoding", "encoding", c.meta.encoding);
  s.add("points", "points", static_cast<std::uint64_t>(c.size()));
  const std::size_t bad = c.count_invalid();
  s.add("invalid_points", "invalid points (NaN/inf)", static_cast<std::uint64_t>(bad));

  std::string ptxt = "x y z: " + coord_type(c);
  JsonWriter pj;
  pj.begin_array();
  pj.begin_object().key("name").value("x y z").key("type").value(coord_type(c)).end_object();
  for (const auto& a : c.attributes) {
    ptxt += "\n" + a.name + ": " + scalar_name(a.type);
    pj.begin_object().key("name").value(a.name).key("type").value(scalar_name(a.type)).end_object();
  }
  pj.end_array();
  s.add_raw("properties", "properties", ptxt, pj.str());

  double lo[3] = {INFINITY, INFINITY, INFINITY}, hi[3] = {-INFINITY, -INFINITY, -INFINITY};
  for (std::size_t i = 0; i < c.size(); ++i) {
    if (!c.valid(i)) continue;
    for (int a = 0; a < 3; ++a) {
      const double v = io::output_coord(c, i, a);
      lo[a] = std::min(lo[a], v);
      hi[a] = std::max(hi[a], v);
    }
  }
  auto vec = [](const double* v) {
    return fmt_short(v[0], 10) + " " + fmt_short(v[1], 10) + " " + fmt_short(v[2], 10);
  };
  auto jvec = [](const double* v) {
    JsonWriter j;
    j.begin_array().value(v[0]).value(v[1]).value(v[2]).end_array();
    return j.str();
  };
  const double ext[3] = {hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]};
  if (bad < c.size()) {
    s.add_raw("bbox_min", "bbox min", vec(lo), jvec(lo));
    s.add_raw("bbox_max", "bbox max", vec(hi), jvec(hi));
    s.add_raw("bbox_size", "bbox size", vec(ext), jvec(ext));
  } else {  // every point NaN/inf: no box (it would read inf / -inf)
    for (const char* k : {"bbox_min", "bbox_max", "bbox_size"})
      s.add_raw(k, std::string(k).replace(4, 1, " "), "undefined (no valid points)", "null");
  }
  s.add_raw("origin", "origin (float32 positions relative to)", vec(c.origin.data()),
            jvec(c.origin.data()));
  const auto sp = spacing_estimate(c, sample);
  // The automatic scale (k = 30, the filter's default) and the octree built for it.
  const float r30 = estimate_radius(c.x.data(), c.y.data(), c.z.data(), c.size(), 30);
  Octree oct;
  oct.build(c.x.data(), c.y.data(), c.z.data(), c.size(), r30);
  std::uint32_t largest = 0;
  for (const std::uint32_t n : oct.cell_count()) largest = std::max(largest, n);
  // Under two distinct points (at float32 precision) no distance sets a scale: the spacing,
  // radius and the readings over balls are undefined (null in JSON), not NaN or 0.
  const bool scaled = std::isfinite(sp.first) && r30 > 0.0f;
  const std::string undefined = "undefined (fewer than two distinct points)";
  auto add_scaled = [&](const std::string& key, const std::string& label, double v,
                        const std::string& unit) {
    if (scaled)
      s.add(key, label, v, unit);
    else
      s.add_raw(key, label, undefined, "null");
  };
  add_scaled("spacing_mean", "spacing (mean nearest-neighbour, sampled)", sp.first, "units");
  add_scaled("spacing_median", "spacing (median nearest-neighbour, sampled)", sp.second, "units");
  add_scaled("radius_k30", "radius (k = 30, estimated)", static_cast<double>(r30), "units");
  s.add("octree_level", "octree level", static_cast<std::uint64_t>(oct.grid().level));
  s.add("octree_cells", "octree cells (non-empty)", static_cast<std::uint64_t>(oct.num_cells()));
  s.add("octree_largest_cell", "octree largest cell (points)", static_cast<std::uint64_t>(largest));
  // What `denoise --base-sigma-n` would be a multiple of (the automatic width: 2.25 x).
  add_scaled("noise", "noise (estimated, quadric fits)", scaled ? estimate_noise(oct, r30) : 0.0,
             "units");
  // Walls thinner than the ball at k = 30: denoise takes the bilateral base over 0.1.
  const ThinWalls walls = scaled ? detect_thin_walls(oct, r30) : ThinWalls{};
  add_scaled("thin_walls", "balls holding two sheets (k = 30)", walls.fraction, "(share)");
  add_scaled("wall_gap", "their median gap", walls.gap, "units");
  // The points the filters leave where they are; when over 10 % of a run's points stay, the
  // filters warn that one radius does not suit the cloud's density.
  add_scaled("sparse_balls", "balls with fewer than 4 points (k = 30)",
             scaled ? sparse_ball_share(oct, r30) : 0.0, "(share)");
  // Under 0.005 denoise widens its similarity width (--featureless-sigma-scale).
  add_scaled("feature_share", "balls of 3 radii misfitting a quadric (k = 30)",
             scaled ? feature_share(oct, r30) : 0.0, "(share)");
  add_extras(s, c);
  if (!c.meta.comments.empty())
    s.add("comments", "comments", static_cast<std::uint64_t>(c.meta.comments.size()));
  return s;
}

void register_info(CLI::App& app, CliContext& ctx) {
  auto* sub = app.add_subcommand("info",
                                 "Describe a cloud: format, points, properties, bounding box, "
                                 "invalid points, spacing, noise");
  auto o = std::make_shared<InfoOptions>();
  sub->add_option("input", o->input, "Input file")->required();
  sub->add_option("--format", o->format,
                  "Input format when the extension does not say (ply, xyz, pcd, las, off, obj)");
  at_least(sub->add_option("--sample", o->sample, "Points sampled for the spacing estimate"), 1)
      ->capture_default_str();
  sub->footer(exit_code_help());
  sub->callback([o, &ctx] {
    ReadOptions ro;
    ro.format = parse_format_option(o->format, "format");
    const PointCloud c = read_cloud(o->input, ro);
    const Summary s = info_summary(o->input, c, o->sample);
    if (ctx.json)
      std::printf("%s\n", s.json().c_str());
    else
      s.print_text(stdout);
  });
}

}  // namespace simfilter::cli
