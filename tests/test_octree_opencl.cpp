// test_octree_opencl.cpp: sf_morton.h compiled as OpenCL C gives the host's cell coordinates, keys
// and distances bit for bit.
#include <gtest/gtest.h>

#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <random>
#include <simfilter/octree.hpp>

#include "common/sf_morton.h"
#include "opencl/context.hpp"
#include "opencl/kernel_sources.hpp"
#include "support/test_support.hpp"

namespace {

// One work-item per point: its cell coordinates, key, decoded key and squared distance to a
// partner point, all through sf_morton.h.
const char* kCheckKernel = R"cl(
#include "common/sf_morton.h"
__kernel void morton_check(__global const float* p, uint n, float mnx, float mny, float mnz,
                           float inv, uint dim, __global uint* cc, __global ulong* key,
                           __global uint* dec, __global float* d2) {
  uint i = get_global_id(0);
  if (i >= n) return;
  float x = p[3 * i], y = p[3 * i + 1], z = p[3 * i + 2];
  uint cx = sf_cell_coord(x, mnx, inv, dim);
  uint cy = sf_cell_coord(y, mny, inv, dim);
  uint cz = sf_cell_coord(z, mnz, inv, dim);
  cc[3 * i] = cx;
  cc[3 * i + 1] = cy;
  cc[3 * i + 2] = cz;
  ulong k = sf_morton_encode(cx, cy, cz);
  key[i] = k;
  dec[3 * i] = sf_morton_decode_x(k);
  dec[3 * i + 1] = sf_morton_decode_y(k);
  dec[3 * i + 2] = sf_morton_decode_z(k);
  uint j = (i * 7919u + 13u) % n;
  d2[i] = sf_dist2(x, y, z, p[3 * j], p[3 * j + 1], p[3 * j + 2]);
}
)cl";

std::uint32_t bits(float f) {
  std::uint32_t b;
  std::memcpy(&b, &f, sizeof b);
  return b;
}

}  // namespace

TEST(OctreeOpenCL, MortonHeaderAgreesWithHostBitForBit) {
  using namespace simfilter::ocl;
  if (list_devices().empty()) {
    if (simfilter_test::in_ci()) FAIL() << "CI=true but no OpenCL device";
    GTEST_SKIP() << "no OpenCL device";
  }
  // Kernel folder: this check kernel plus the embedded sf_morton.h, read through
  // SIMFILTER_KERNEL_DIR exactly as the library's own kernels are assembled.
  const std::string dir = simfilter_test::temp_dir();
  std::filesystem::create_directories(dir + "/common");
  std::size_t count = 0;
  const EmbeddedSource* src = embedded_sources(&count);
  bool found = false;
  for (std::size_t i = 0; i < count; ++i)
    if (std::string(src[i].path) == "common/sf_morton.h") {
      std::ofstream(dir + "/common/sf_morton.h") << src[i].text;
      found = true;
    }
  ASSERT_TRUE(found) << "common/sf_morton.h is not embedded";
  std::ofstream(dir + "/morton_check.cl") << kCheckKernel;

  // Points: a surface-like random cloud, plus positions exactly on and one float step around
  // cell faces, below the grid, past its top, and non-finite ones.
  const std::uint32_t seed = 31337;
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(-3.f, 5.f);
  std::vector<float> x, y, z;
  for (int i = 0; i < 20000; ++i) {
    x.push_back(u(rng));
    y.push_back(u(rng));
    z.push_back(0.01f * u(rng) * u(rng));
  }
  simfilter::Octree oct;
  oct.build(x.data(), y.data(), z.data(), x.size(), 0.013f);
  const simfilter::OctreeGrid g = oct.grid();
  const float inf = std::numeric_limits<float>::infinity();
  for (std::uint32_t c = 0; c <= g.dim; c += 7) {
    const float face = g.min[0] + static_cast<float>(c) * g.cell;
    for (float v : {face, std::nextafter(face, -inf), std::nextafter(face, inf)}) {
      x.push_back(v);
      y.push_back(g.min[1] + (static_cast<float>(c) + 0.5f) * g.cell);
      z.push_back(v - g.min[0] + g.min[2]);
    }
  }
  const float odd[] = {-1e30f, 1e30f, inf, -inf, std::numeric_limits<float>::quiet_NaN(), -0.f};
  for (float v : odd) {
    x.push_back(v);
    y.push_back(1.f);
    z.push_back(v);
  }
  const std::size_t n = x.size();
  std::vector<float> p(3 * n);
  for (std::size_t i = 0; i < n; ++i) {
    p[3 * i] = x[i];
    p[3 * i + 1] = y[i];
    p[3 * i + 2] = z[i];
  }

  setenv("SIMFILTER_KERNEL_DIR", dir.c_str(), 1);
  std::vector<cl_uint> cc(3 * n), dec(3 * n);
  std::vector<cl_ulong> key(n);
  std::vector<float> d2(n);
  {
    auto ctx = Context::create();
    Kernel k = ctx->kernel("morton_check.cl", "", "morton_check");
    auto bp = ctx->upload(p);
    auto bcc = ctx->buffer<cl_uint>(3 * n, CL_MEM_WRITE_ONLY);
    auto bkey = ctx->buffer<cl_ulong>(n, CL_MEM_WRITE_ONLY);
    auto bdec = ctx->buffer<cl_uint>(3 * n, CL_MEM_WRITE_ONLY);
    auto bd2 = ctx->buffer<float>(n, CL_MEM_WRITE_ONLY);
    k.args(bp, static_cast<cl_uint>(n), g.min[0], g.min[1], g.min[2], g.inv_cell,
           static_cast<cl_uint>(g.dim), bcc, bkey, bdec, bd2);
    ctx->run(k, n, 64);
    read(ctx->queue(), bcc, cc);
    read(ctx->queue(), bkey, key);
    read(ctx->queue(), bdec, dec);
    read(ctx->queue(), bd2, d2);
  }
  unsetenv("SIMFILTER_KERNEL_DIR");

  for (std::size_t i = 0; i < n; ++i) {
    SCOPED_TRACE("point " + std::to_string(i) + " seed " + std::to_string(seed));
    const sf_uint hc[3] = {sf_cell_coord(x[i], g.min[0], g.inv_cell, g.dim),
                           sf_cell_coord(y[i], g.min[1], g.inv_cell, g.dim),
                           sf_cell_coord(z[i], g.min[2], g.inv_cell, g.dim)};
    for (int a = 0; a < 3; ++a) {
      ASSERT_EQ(cc[3 * i + a], hc[a]) << "axis " << a;
      ASSERT_EQ(dec[3 * i + a], hc[a]) << "axis " << a;
    }
    ASSERT_EQ(key[i], oct.key_of(x[i], y[i], z[i]));
    const std::size_t j = (i * 7919u + 13u) % n;
    const float want = sf_dist2(x[i], y[i], z[i], x[j], y[j], z[j]);
    if (std::isnan(want))
      ASSERT_TRUE(std::isnan(d2[i]));
    else
      ASSERT_EQ(bits(d2[i]), bits(want)) << d2[i] << " vs " << want;
  }
}
