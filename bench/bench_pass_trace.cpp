// bench_pass_trace.cpp: where the two backends' passes diverge, stage by stage and decision by
// decision.
//
// Usage: bench_pass_trace CLOUD [--search N] [--passes N] [--mcm-taper T] [--cell-scale S]
//
// Runs denoise()'s flow pass by pass through the stage interface, the reference backend on its
// own outputs and the OpenCL backend on its own, and counts per pass the points whose discrete
// decisions differ: MCM ball counts (each step), ball counts and cells on the smooth cloud,
// normal signs, frame axes (sign flips, swaps), degenerate and isolated flags, orientation-rule
// rotations, candidate counts; then sigma and the outputs (fraction within 1e-4 r, p99.9, max).
// Where the inputs of a pass differ it also runs the reference on the OpenCL input, which
// separates the filter's sensitivity to its input from a difference of the backends. At the end
// the traced reference output is checked bit for bit against denoise() itself (orientation
// AwayFromCentroid), so that the trace is known to be the pipeline's flow.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <numeric>
#include <simfilter/denoise.hpp>
#include <simfilter/error.hpp>
#include <simfilter/io.hpp>
#include <simfilter/octree.hpp>
#include <string>
#include <vector>

#include "opencl/opencl_backend.hpp"
#include "pipeline/stages.hpp"

namespace {

using namespace simfilter;
using namespace simfilter::pipeline;

// Every per-point result of one pass, in input order.
struct PassTrace {
  std::vector<std::vector<int>> mcm_ball;               // ball count in each MCM step
  std::vector<std::vector<float>> mcm_x, mcm_y, mcm_z;  // positions after each MCM step
  std::vector<int> ball;                                // ball count on the smooth cloud
  std::vector<std::uint64_t> cell;                      // cell key of p_S
  std::vector<float> nx, ny, nz, fx, fy, fz, tx, ty, tz, ox, oy, oz;  // f: t1 before the rule
  std::vector<std::uint8_t> flags;
  std::vector<std::uint32_t> ncand;
  float sigma = 0.f;
};

template <class T>
std::vector<T> to_input_order(const std::vector<T>& v, const std::vector<std::uint32_t>& index) {
  std::vector<T> o(v.size());
  for (std::size_t k = 0; k < index.size(); ++k) o[index[k]] = v[k];
  return o;
}

std::vector<int> ball_counts(const Octree& tree, const std::vector<float>& x,
                             const std::vector<float>& y, const std::vector<float>& z, float r) {
  std::vector<int> c(x.size());
  std::vector<std::uint32_t> ball;
  for (std::size_t k = 0; k < x.size(); ++k) {
    ball.clear();
    tree.ball(x[k], y[k], z[k], r, ball);
    c[k] = static_cast<int>(ball.size());
  }
  return c;
}

double median(std::vector<float> v) {
  if (v.empty()) return 0.0;
  const std::size_t mid = (v.size() - 1) / 2;
  std::nth_element(v.begin(), v.begin() + mid, v.end());
  double m = v[mid];
  if (v.size() % 2 == 0) m = 0.5 * (m + *std::min_element(v.begin() + mid + 1, v.end()));
  return m;
}

// One pass as denoise() runs it (host/pipeline/denoise.cpp, run_analysis and the similarity).
PassTrace run_pass(StageBackend& be, const std::vector<float>& x, const std::vector<float>& y,
                   const std::vector<float>& z, StageParams sp, const DenoiseParams& p) {
  PassTrace t;
  Buffers b;
  b.n = x.size();
  b.px = b.sx = x;
  b.py = b.sy = y;
  b.pz = b.sz = z;
  b.flags.assign(b.n, 0);
  b.input_index.resize(b.n);
  std::iota(b.input_index.begin(), b.input_index.end(), 0u);
  Octree tree;
  for (int it = 0; it < p.mcm_iterations; ++it) {
    tree.build(b.sx.data(), b.sy.data(), b.sz.data(), b.n, sp.cell_edge, 0);
    b.permute(tree.order());
    t.mcm_ball.push_back(
        to_input_order(ball_counts(tree, b.sx, b.sy, b.sz, sp.radius), b.input_index));
    be.mcm_step(tree, sp, b);
    t.mcm_x.push_back(to_input_order(b.sx, b.input_index));
    t.mcm_y.push_back(to_input_order(b.sy, b.input_index));
    t.mcm_z.push_back(to_input_order(b.sz, b.input_index));
  }
  tree.build(b.sx.data(), b.sy.data(), b.sz.data(), b.n, sp.cell_edge, 0);
  b.permute(tree.order());
  const std::size_t n = b.n;
  for (auto* v : {&b.vx, &b.vy, &b.vz, &b.nx, &b.ny, &b.nz, &b.t1x, &b.t1y, &b.t1z, &b.ox, &b.oy,
                  &b.oz, &b.wsum})
    v->assign(n, 0.f);
  b.ncand.assign(n, 0);
  b.grid = p.grid;
  b.desc.assign(n * static_cast<std::size_t>(p.grid * p.grid), 0.f);
  std::vector<std::uint64_t> cell(n);
  for (std::size_t k = 0; k < n; ++k) {
    b.vx[k] = b.px[k] - b.sx[k];
    b.vy[k] = b.py[k] - b.sy[k];
    b.vz[k] = b.pz[k] - b.sz[k];
    cell[k] = tree.key_of(b.sx[k], b.sy[k], b.sz[k]);
  }
  t.ball = to_input_order(ball_counts(tree, b.sx, b.sy, b.sz, sp.radius), b.input_index);
  t.cell = to_input_order(cell, b.input_index);
  be.normals(tree, sp, b);
  be.frames(tree, sp, b);
  t.fx = to_input_order(b.t1x, b.input_index);
  t.fy = to_input_order(b.t1y, b.input_index);
  t.fz = to_input_order(b.t1z, b.input_index);
  be.descriptors(tree, sp, b);
  std::vector<float> h;
  for (std::size_t k = 0; k < n; ++k)
    if (!(b.flags[k] & SF_FLAG_ISOLATED))
      h.push_back(std::fabs(b.vx[k] * b.nx[k] + b.vy[k] * b.ny[k] + b.vz[k] * b.nz[k]));
  sp.sigma = static_cast<float>(
      std::max(p.sigma_scale * 1.4826 * median(h), 1e-6 * static_cast<double>(sp.radius)));
  t.sigma = sp.sigma;
  be.similarity(tree, sp, b);
  const auto& ii = b.input_index;
  t.nx = to_input_order(b.nx, ii), t.ny = to_input_order(b.ny, ii), t.nz = to_input_order(b.nz, ii);
  t.tx = to_input_order(b.t1x, ii), t.ty = to_input_order(b.t1y, ii);
  t.tz = to_input_order(b.t1z, ii);
  t.ox = to_input_order(b.ox, ii), t.oy = to_input_order(b.oy, ii), t.oz = to_input_order(b.oz, ii);
  t.flags = to_input_order(b.flags, ii);
  t.ncand = to_input_order(b.ncand, ii);
  return t;
}

double dist(const std::vector<float>& ax, const std::vector<float>& ay,
            const std::vector<float>& az, const std::vector<float>& bx,
            const std::vector<float>& by, const std::vector<float>& bz, std::size_t i) {
  const double dx = ax[i] - static_cast<double>(bx[i]), dy = ay[i] - static_cast<double>(by[i]),
               dz = az[i] - static_cast<double>(bz[i]);
  return std::sqrt(dx * dx + dy * dy + dz * dz);
}

float dot(const std::vector<float>& ax, const std::vector<float>& ay, const std::vector<float>& az,
          const std::vector<float>& bx, const std::vector<float>& by, const std::vector<float>& bz,
          std::size_t i) {
  return ax[i] * bx[i] + ay[i] * by[i] + az[i] * bz[i];
}

void compare(const std::string& what, const PassTrace& a, const PassTrace& b, float r) {
  const std::size_t n = a.ox.size();
  std::printf("== %s\n  MCM steps, points whose ball count differs / moved > 1e-4 r:",
              what.c_str());
  for (std::size_t s = 0; s < a.mcm_ball.size(); ++s) {
    std::size_t diff = 0, far = 0;
    for (std::size_t i = 0; i < n; ++i) {
      diff += a.mcm_ball[s][i] != b.mcm_ball[s][i];
      far += dist(a.mcm_x[s], a.mcm_y[s], a.mcm_z[s], b.mcm_x[s], b.mcm_y[s], b.mcm_z[s], i) >
             1e-4 * r;
    }
    std::printf(" %zu/%zu", diff, far);
  }
  std::size_t ball = 0, cell = 0, nsign = 0, tflip = 0, tswap = 0, degen = 0, iso = 0, rule = 0,
              ncand = 0, far = 0;
  std::vector<double> e(n);
  for (std::size_t i = 0; i < n; ++i) {
    ball += a.ball[i] != b.ball[i];
    cell += a.cell[i] != b.cell[i];
    const float nd = dot(a.nx, a.ny, a.nz, b.nx, b.ny, b.nz, i);
    nsign += nd < 0.f;
    const float fd = dot(a.fx, a.fy, a.fz, b.fx, b.fy, b.fz, i) * (nd < 0.f ? -1.f : 1.f);
    tflip += fd < -0.5f;
    tswap += std::fabs(fd) <= 0.5f;
    degen += ((a.flags[i] ^ b.flags[i]) & SF_FLAG_DEGENERATE) != 0;
    iso += ((a.flags[i] ^ b.flags[i]) & (SF_FLAG_ISOLATED | SF_FLAG_ISOLATED_MCM)) != 0;
    const bool ra = dot(a.fx, a.fy, a.fz, a.tx, a.ty, a.tz, i) < 0.f;
    const bool rb = dot(b.fx, b.fy, b.fz, b.tx, b.ty, b.tz, i) < 0.f;
    rule += ra != rb;
    ncand += a.ncand[i] != b.ncand[i];
    e[i] = dist(a.ox, a.oy, a.oz, b.ox, b.oy, b.oz, i) / r;
    far += e[i] > 1e-4;
  }
  std::sort(e.begin(), e.end());
  std::printf("\n  smooth cloud: ball count differs %zu, cell differs %zu\n", ball, cell);
  std::printf(
      "  normal sign flips %zu; frame t1 flips %zu, swaps %zu; degenerate differs %zu, "
      "isolated differs %zu; orientation rule differs %zu; candidate count differs %zu\n",
      nsign, tflip, tswap, degen, iso, rule, ncand);
  std::printf(
      "  sigma %.9g vs %.9g; output: %.4f %% within 1e-4 r (%zu beyond), p99.9 %.3g r, "
      "max %.3g r\n",
      a.sigma, b.sigma, 100.0 * static_cast<double>(n - far) / static_cast<double>(n), far,
      e[std::min(n - 1, static_cast<std::size_t>(std::ceil(0.999 * n)) - 1)], e.back());
}

int usage() {
  std::fprintf(stderr,
               "usage: bench_pass_trace CLOUD [--search N] [--passes N] [--mcm-taper T] "
               "[--cell-scale S]\n");
  return 2;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) return usage();
  DenoiseParams p;
  p.orientation = NormalOrientation::AwayFromCentroid;
  for (int i = 2; i + 1 < argc; i += 2) {
    const std::string k = argv[i];
    const double v = std::atof(argv[i + 1]);
    if (k == "--search")
      p.search = static_cast<int>(v);
    else if (k == "--passes")
      p.passes = static_cast<int>(v);
    else if (k == "--mcm-taper")
      p.mcm_taper = v;
    else if (k == "--cell-scale")
      p.cell_scale = v;
    else
      return usage();
  }
  try {
    PointCloud cloud = read_cloud(argv[1]);
    for (std::size_t i = 0; i < cloud.size(); ++i)
      if (!cloud.valid(i)) throw UsageError("the trace takes clouds without invalid points");
    const std::vector<float> x0 = cloud.x, y0 = cloud.y, z0 = cloud.z;
    const std::size_t n = x0.size();
    StageParams sp;
    sp.radius = estimate_radius(x0.data(), y0.data(), z0.data(), n, p.neighbors);
    double d2 = 0.0;  // the bounding-box diagonal, for the automatic cell scale
    for (const auto* c : {&x0, &y0, &z0}) {
      const auto mm = std::minmax_element(c->begin(), c->end());
      d2 += (double(*mm.second) - *mm.first) * (double(*mm.second) - *mm.first);
    }
    sp.cell_edge = static_cast<float>(static_cast<double>(sp.radius) *
                                      cell_scale_for(p, sp.radius, std::sqrt(d2)));
    sp.grid = p.grid;
    sp.search = p.search;
    sp.frame_gap = static_cast<float>(p.frame_gap);
    sp.mcm_taper = static_cast<float>(p.mcm_taper);
    sp.orientation = NormalOrientation::AwayFromCentroid;
    double c[3] = {0, 0, 0};
    for (std::size_t k = 0; k < n; ++k) c[0] += x0[k], c[1] += y0[k], c[2] += z0[k];
    for (int a = 0; a < 3; ++a) sp.orient_point[a] = static_cast<float>(c[a] / n);
    auto ref = make_reference_backend();
    auto ocl = make_opencl_backend(std::string());
    std::printf("%s: %zu points, r %g, search %d, passes %d, mcm_taper %g; OpenCL device %s\n",
                argv[1], n, sp.radius, p.search, p.passes, p.mcm_taper, ocl->device().c_str());
    std::vector<float> rx = x0, ry = y0, rz = z0, qx = x0, qy = y0, qz = z0;
    for (int pass = 0; pass < p.passes; ++pass) {
      const PassTrace tr = run_pass(*ref, rx, ry, rz, sp, p);
      const PassTrace to = run_pass(*ocl, qx, qy, qz, sp, p);
      const std::string name = "pass " + std::to_string(pass + 1);
      compare(name + ": reference vs OpenCL, each on its own previous output", tr, to, sp.radius);
      if (rx != qx || ry != qy || rz != qz)
        compare(name + ": reference on the reference's input vs on the OpenCL input", tr,
                run_pass(*ref, qx, qy, qz, sp, p), sp.radius);
      rx = tr.ox, ry = tr.oy, rz = tr.oz, qx = to.ox, qy = to.oy, qz = to.oz;
    }
    p.backend = Backend::Reference;
    denoise(cloud, p);
    const bool same = cloud.x == rx && cloud.y == ry && cloud.z == rz;
    std::printf("trace of the reference equals denoise() bit for bit: %s\n", same ? "yes" : "NO");
    return same ? 0 : 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_pass_trace: %s\n", e.what());
    return 1;
  }
}
