// test_opencl_support.hpp: shared pieces of the OpenCL equivalence tests: one device context per
// test binary, the synthetic and real clouds, error statistics, and a stage-by-stage runner that
// feeds both backends the reference's inputs.
#pragma once
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <fstream>
#include <memory>
#include <numeric>
#include <random>
#include <simfilter/octree.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "common/sf_geom.h"
#include "opencl/compute_context.hpp"
#include "opencl/context.hpp"
#include "opencl/opencl_backend.hpp"
#include "pipeline/stages.hpp"
#include "support/test_support.hpp"

namespace ocl_test {

using simfilter::pipeline::Buffers;
using simfilter::pipeline::StageBackend;
using simfilter::pipeline::StageParams;

// One context for the whole binary: PoCL compiles take seconds, so each program is built once.
inline std::shared_ptr<simfilter::ocl::Context> shared_context() {
  static std::shared_ptr<simfilter::ocl::Context> ctx = [] {
    return simfilter::ocl::list_devices().empty() ? nullptr : simfilter::ocl::Context::create();
  }();
  return ctx;
}

// The same context as the public handle DenoiseParams::context takes.
inline std::shared_ptr<simfilter::ComputeContext> shared_compute_context() {
  static std::shared_ptr<simfilter::ComputeContext> ctx =
      shared_context() ? std::make_shared<simfilter::ComputeContext>(shared_context()) : nullptr;
  return ctx;
}

// Under CI=true a missing OpenCL platform is a failure, elsewhere the test is skipped.
#define OCL_REQUIRE_DEVICE()                                                          \
  do {                                                                                \
    if (!ocl_test::shared_context()) {                                                \
      if (simfilter_test::in_ci()) FAIL() << "CI=true but no OpenCL platform/device"; \
      GTEST_SKIP() << "no OpenCL device";                                             \
    }                                                                                 \
  } while (0)

struct Cloud {
  std::string name;
  std::vector<float> x, y, z;
  std::size_t size() const { return x.size(); }
};

// Points on the surface of the unit cube [-0.5, 0.5]^3 with Gaussian noise (sd = noise).
inline Cloud noisy_cube(std::size_t n, float noise, std::uint32_t seed) {
  Cloud c;
  c.name = "cube(seed " + std::to_string(seed) + ")";
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(-0.5f, 0.5f);
  std::uniform_int_distribution<int> face(0, 5);
  std::normal_distribution<float> g(0.f, noise);
  for (std::size_t i = 0; i < n; ++i) {
    float p[3] = {u(rng), u(rng), u(rng)};
    const int f = face(rng);
    p[f / 2] = (f % 2) ? 0.5f : -0.5f;
    c.x.push_back(p[0] + g(rng));
    c.y.push_back(p[1] + g(rng));
    c.z.push_back(p[2] + g(rng));
  }
  return c;
}

// A thin wall: two unit squares z = 0 and z = gap, n / 2 points each, with noise.
inline Cloud noisy_slab(std::size_t n, float gap, float noise, std::uint32_t seed) {
  Cloud c;
  c.name = "slab(seed " + std::to_string(seed) + ")";
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(0.f, 1.f);
  std::normal_distribution<float> g(0.f, noise);
  for (std::size_t i = 0; i < n; ++i) {
    c.x.push_back(u(rng) + g(rng));
    c.y.push_back(u(rng) + g(rng));
    c.z.push_back((i % 2 ? gap : 0.f) + g(rng));
  }
  return c;
}

// Closed cylinder of radius 0.5 and height 1 (caps included, uniform by area), with noise.
inline Cloud noisy_cylinder(std::size_t n, float noise, std::uint32_t seed) {
  Cloud c;
  c.name = "cylinder(seed " + std::to_string(seed) + ")";
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(0.f, 1.f);
  std::normal_distribution<float> g(0.f, noise);
  const float side = 3.14159265f * 1.0f, cap = 3.14159265f * 0.25f;
  for (std::size_t i = 0; i < n; ++i) {
    const float pick = u(rng) * (side + 2.f * cap);
    const float t = 6.2831853f * u(rng);
    float x, y, z;
    if (pick < side) {
      x = 0.5f * std::cos(t);
      y = 0.5f * std::sin(t);
      z = u(rng) - 0.5f;
    } else {
      const float rr = 0.5f * std::sqrt(u(rng));
      x = rr * std::cos(t);
      y = rr * std::sin(t);
      z = pick < side + cap ? -0.5f : 0.5f;
    }
    c.x.push_back(x + g(rng));
    c.y.push_back(y + g(rng));
    c.z.push_back(z + g(rng));
  }
  return c;
}

// The first three numbers of each vertex line of an ASCII .xyz or .ply file, every `step`-th
// point, centred on the bounding box (as the library does before working in float).
inline Cloud load_ascii(const std::string& rel, std::size_t step) {
  Cloud c;
  c.name = rel;
  const std::string path = simfilter_test::data_file(rel);
  std::ifstream in(path);
  std::string line;
  long long vertices = -1;
  if (rel.size() > 4 && rel.compare(rel.size() - 4, 4, ".ply") == 0) {
    while (std::getline(in, line) && line.rfind("end_header", 0) != 0)
      if (line.rfind("element vertex", 0) == 0) vertices = std::stoll(line.substr(15));
  }
  std::vector<double> x, y, z;
  for (long long k = 0; (vertices < 0 || k < vertices) && std::getline(in, line); ++k) {
    std::istringstream ls(line);
    double a, b, d;
    if (!(ls >> a >> b >> d)) continue;
    if (static_cast<std::size_t>(k) % step) continue;
    x.push_back(a);
    y.push_back(b);
    z.push_back(d);
  }
  if (x.empty()) return c;
  double lo[3] = {x[0], y[0], z[0]}, hi[3] = {x[0], y[0], z[0]};
  for (std::size_t i = 0; i < x.size(); ++i) {
    lo[0] = std::min(lo[0], x[i]), hi[0] = std::max(hi[0], x[i]);
    lo[1] = std::min(lo[1], y[i]), hi[1] = std::max(hi[1], y[i]);
    lo[2] = std::min(lo[2], z[i]), hi[2] = std::max(hi[2], z[i]);
  }
  for (std::size_t i = 0; i < x.size(); ++i) {
    c.x.push_back(static_cast<float>(x[i] - 0.5 * (lo[0] + hi[0])));
    c.y.push_back(static_cast<float>(y[i] - 0.5 * (lo[1] + hi[1])));
    c.z.push_back(static_cast<float>(z[i] - 0.5 * (lo[2] + hi[2])));
  }
  return c;
}

// Maximum and 99.9th percentile of a set of absolute errors, with the count compared.
struct ErrorStats {
  double max = 0.0, p999 = 0.0;
  std::size_t count = 0, exact = 0;  ///< compared, and of those bit-identical (error 0)
};

inline ErrorStats error_stats(std::vector<double> e) {
  ErrorStats s;
  s.count = e.size();
  if (e.empty()) return s;
  s.exact = static_cast<std::size_t>(std::count(e.begin(), e.end(), 0.0));
  std::sort(e.begin(), e.end());
  s.max = e.back();
  s.p999 = e[std::min(e.size() - 1, static_cast<std::size_t>(std::ceil(0.999 * e.size())) - 1)];
  return s;
}

inline std::string describe(const std::string& what, const ErrorStats& s) {
  std::ostringstream o;
  o << what << ": " << s.count << " compared, " << s.exact << " bit-identical, max " << s.max
    << ", p99.9 " << s.p999;
  return o.str();
}

inline double dist3(const std::vector<float>& ax, const std::vector<float>& ay,
                    const std::vector<float>& az, const std::vector<float>& bx,
                    const std::vector<float>& by, const std::vector<float>& bz, std::size_t k) {
  const double dx = static_cast<double>(ax[k]) - bx[k], dy = static_cast<double>(ay[k]) - by[k],
               dz = static_cast<double>(az[k]) - bz[k];
  return std::sqrt(dx * dx + dy * dy + dz * dz);
}

// A stage pipeline as the orchestration runs it, with both backends given the same (reference)
// inputs at every stage; each stage's reference and OpenCL outputs are kept for comparison.
struct StageOutputs {
  Buffers ref, ocl;
};

struct PipelineTrace {
  float radius = 0.f;
  StageParams sp;
  std::vector<StageOutputs> mcm;            ///< per MCM iteration
  std::vector<simfilter::Octree> mcm_tree;  ///< the tree each MCM step was given
  StageOutputs normals, frames, descriptors, similarity, bilateral;
  simfilter::Octree smooth_tree, noisy_tree;
};

// The pipeline's buffers at the start of a pass over c: input and smooth positions equal, no
// flags, identity input order.
inline Buffers input_buffers(const Cloud& c) {
  Buffers b;
  b.n = c.size();
  b.px = b.sx = c.x;
  b.py = b.sy = c.y;
  b.pz = b.sz = c.z;
  b.flags.assign(b.n, 0);
  b.input_index.resize(b.n);
  std::iota(b.input_index.begin(), b.input_index.end(), 0u);
  return b;
}

// Runs MCM (iterations), then the analysis and similarity on the reference's smooth cloud.
inline PipelineTrace trace_pipeline(const Cloud& c, StageBackend& ref, StageBackend& ocl,
                                    int iterations, int grid, bool rbf) {
  using namespace simfilter;
  PipelineTrace t;
  t.radius = estimate_radius(c.x.data(), c.y.data(), c.z.data(), c.size(), 30);
  StageParams& sp = t.sp;
  sp.radius = t.radius;
  sp.grid = grid;
  sp.interpolation = rbf ? Interpolation::RbfSolve : Interpolation::NormalizedGaussian;
  sp.orientation = NormalOrientation::AwayFromCentroid;
  Buffers b = input_buffers(c);
  Octree tree;
  for (int it = 0; it < iterations; ++it) {
    // Odd steps with the ball-boundary taper (DenoiseParams::mcm_taper): both weightings compared.
    sp.mcm_taper = it % 2 ? 0.05f : 0.f;
    tree.build(b.sx.data(), b.sy.data(), b.sz.data(), b.n, sp.radius, 1);
    b.permute(tree.order());
    StageOutputs s{b, b};
    t.mcm_tree.push_back(tree);
    ref.mcm_step(tree, sp, s.ref);
    ocl.mcm_step(tree, sp, s.ocl);
    b = s.ref;
    t.mcm.push_back(std::move(s));
  }
  sp.mcm_taper = 0.f;
  tree.build(b.sx.data(), b.sy.data(), b.sz.data(), b.n, sp.radius, 1);
  b.permute(tree.order());
  for (auto* v : {&b.vx, &b.vy, &b.vz, &b.nx, &b.ny, &b.nz, &b.t1x, &b.t1y, &b.t1z, &b.ox, &b.oy,
                  &b.oz, &b.wsum})
    v->assign(b.n, 0.f);
  b.ncand.assign(b.n, 0);
  b.grid = grid;
  b.desc.assign(b.n * static_cast<std::size_t>(grid * grid), 0.f);
  for (std::size_t k = 0; k < b.n; ++k) {
    b.vx[k] = b.px[k] - b.sx[k];
    b.vy[k] = b.py[k] - b.sy[k];
    b.vz[k] = b.pz[k] - b.sz[k];
  }
  double cen[3] = {0, 0, 0};
  for (std::size_t k = 0; k < c.size(); ++k) cen[0] += c.x[k], cen[1] += c.y[k], cen[2] += c.z[k];
  for (int a = 0; a < 3; ++a) sp.orient_point[a] = static_cast<float>(cen[a] / c.size());

  auto stage = [&](StageOutputs& s,
                   void (StageBackend::*fn)(const Octree&, const StageParams&, Buffers&)) {
    s.ref = b;
    s.ocl = b;
    (ref.*fn)(tree, sp, s.ref);
    (ocl.*fn)(tree, sp, s.ocl);
    b = s.ref;
  };
  stage(t.normals, &StageBackend::normals);
  stage(t.frames, &StageBackend::frames);
  stage(t.descriptors, &StageBackend::descriptors);
  // sigma as the orchestration sets it: 0.5 x 1.4826 x median |<V, n>|.
  std::vector<float> h;
  for (std::size_t k = 0; k < b.n; ++k)
    if (!(b.flags[k] & SF_FLAG_ISOLATED))
      h.push_back(std::fabs(b.vx[k] * b.nx[k] + b.vy[k] * b.ny[k] + b.vz[k] * b.nz[k]));
  std::nth_element(h.begin(), h.begin() + h.size() / 2, h.end());
  sp.sigma = std::max(0.5f * 1.4826f * h[h.size() / 2], 1e-6f * sp.radius);
  stage(t.similarity, &StageBackend::similarity);
  t.smooth_tree = tree;

  // One bilateral step on the noisy input.
  Buffers bb;
  bb.resize(c.size(), grid);
  bb.px = c.x, bb.py = c.y, bb.pz = c.z;
  std::iota(bb.input_index.begin(), bb.input_index.end(), 0u);
  Octree nt;
  nt.build(bb.px.data(), bb.py.data(), bb.pz.data(), bb.n, sp.radius, 1);
  bb.permute(nt.order());
  sp.sigma_d = 0.5f * sp.radius;
  sp.sigma_n = 0.3f * sp.radius;
  t.bilateral.ref = bb;
  t.bilateral.ocl = bb;
  ref.bilateral_step(nt, sp, t.bilateral.ref);
  ocl.bilateral_step(nt, sp, t.bilateral.ocl);
  t.noisy_tree = nt;
  return t;
}

}  // namespace ocl_test
