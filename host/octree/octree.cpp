// octree.cpp: build and queries of the single-level linear octree (Morton-sorted cells).
#include <algorithm>
#include <cfloat>
#include <cmath>
#include <simfilter/error.hpp>
#include <simfilter/octree.hpp>
#include <string>

#include "common/sf_morton.h"
#include "octree/octree_internal.hpp"

namespace simfilter {

namespace octree_detail {

double rounding_margin(int level) {
  return std::ldexp(1.0, level - 20) + std::ldexp(1.0, -16);
}

namespace {
// True when a ball of radius r fits in the 3x3x3 block at this cell edge, rounding included.
bool edge_fits(double r, float inv_cell, int level) {
  return r * static_cast<double>(inv_cell) * (1.0 + rounding_margin(level)) <= 1.0;
}
}  // namespace

OctreeGrid choose_grid(const float lo[3], const float hi[3], bool any, float r) {
  OctreeGrid g;
  double extent = 0.0;
  if (any) {
    for (int a = 0; a < 3; ++a) {
      g.min[a] = lo[a];
      extent = std::max(extent, static_cast<double>(hi[a]) - static_cast<double>(lo[a]));
    }
  }
  // Edge of the enclosing cube, rounded up to a float so it still covers the box.
  float edge = static_cast<float>(std::min(extent, static_cast<double>(FLT_MAX)));
  if (static_cast<double>(edge) < extent) edge = std::nextafter(edge, FLT_MAX);
  const double rr =
      (r > 0.f) ? std::min(static_cast<double>(r), static_cast<double>(FLT_MAX)) : 0.0;

  if (edge > 0.f) {
    for (int level = SF_MORTON_MAX_LEVEL; level >= 0; --level) {
      const float h = std::ldexp(edge, -level);
      if (!(h > 0.f) || !(h >= FLT_MIN)) continue;  // keep the cell edge a normal float
      const float inv = 1.0f / h;
      if (edge_fits(rr, inv, level)) {
        g.level = level;
        g.cell = h;
        g.inv_cell = inv;
        g.dim = 1u << level;
        return g;
      }
    }
  }
  // r exceeds the box (or the box is a point): one cell, grown until the ball fits.
  float h =
      static_cast<float>(std::max(static_cast<double>(edge), rr * (1.0 + rounding_margin(0))));
  if (!(h > 0.f)) h = 1.f;
  if (h < FLT_MIN) h = FLT_MIN;
  while (!edge_fits(rr, 1.0f / h, 0) && h < FLT_MAX) h = std::nextafter(h, FLT_MAX);
  g.level = 0;
  g.cell = h;
  g.inv_cell = 1.0f / h;
  g.dim = 1u;
  return g;
}

}  // namespace octree_detail

using namespace octree_detail;

namespace {

struct CellCoord {
  sf_uint x, y, z;
};

CellCoord cell_of(const OctreeGrid& g, float x, float y, float z) {
  return {sf_cell_coord(x, g.min[0], g.inv_cell, g.dim),
          sf_cell_coord(y, g.min[1], g.inv_cell, g.dim),
          sf_cell_coord(z, g.min[2], g.inv_cell, g.dim)};
}

std::uint32_t lookup(const std::vector<std::uint64_t>& keys, std::uint64_t key) {
  const auto it = std::lower_bound(keys.begin(), keys.end(), key);
  if (it == keys.end() || *it != key) return Octree::kNone;
  return static_cast<std::uint32_t>(it - keys.begin());
}

// Calls fn(cell index) for every non-empty cell of the block of half-width w around c, in
// canonical order: dz outermost, then dy, then dx, each ascending.
template <class Fn>
void for_each_block_cell(const OctreeGrid& g, const std::vector<std::uint64_t>& keys, CellCoord c,
                         int w, const Fn& fn) {
  if (keys.empty()) return;
  const long long dim = g.dim, hw = std::max(0, w);
  const long long z0 = std::max(0LL, c.z - hw), z1 = std::min(dim - 1, c.z + hw);
  const long long y0 = std::max(0LL, c.y - hw), y1 = std::min(dim - 1, c.y + hw);
  const long long x0 = std::max(0LL, c.x - hw), x1 = std::min(dim - 1, c.x + hw);
  for (long long cz = z0; cz <= z1; ++cz)
    for (long long cy = y0; cy <= y1; ++cy)
      for (long long cx = x0; cx <= x1; ++cx) {
        const std::uint32_t ci =
            lookup(keys, sf_morton_encode(static_cast<sf_uint>(cx), static_cast<sf_uint>(cy),
                                          static_cast<sf_uint>(cz)));
        if (ci != Octree::kNone) fn(ci);
      }
}

}  // namespace

void Octree::build(const float* x, const float* y, const float* z, std::size_t n,
                   float min_cell_edge, int threads) {
  if (n >= static_cast<std::size_t>(kNone))
    throw UsageError("octree: too many points (" + std::to_string(n) + "), at most 4294967294");
  const int workers = worker_count(threads, n);

  // Bounding box and count of the finite points, per chunk.
  struct Part {
    float lo[3] = {FLT_MAX, FLT_MAX, FLT_MAX};
    float hi[3] = {-FLT_MAX, -FLT_MAX, -FLT_MAX};
    std::size_t valid = 0, offset = 0;
  };
  std::vector<Part> parts(static_cast<std::size_t>(workers));
  parallel_chunks(workers, n, [&](int t, std::size_t b, std::size_t e) {
    Part& p = parts[static_cast<std::size_t>(t)];
    for (std::size_t i = b; i < e; ++i) {
      if (!(std::isfinite(x[i]) && std::isfinite(y[i]) && std::isfinite(z[i]))) continue;
      p.lo[0] = std::min(p.lo[0], x[i]);
      p.lo[1] = std::min(p.lo[1], y[i]);
      p.lo[2] = std::min(p.lo[2], z[i]);
      p.hi[0] = std::max(p.hi[0], x[i]);
      p.hi[1] = std::max(p.hi[1], y[i]);
      p.hi[2] = std::max(p.hi[2], z[i]);
      ++p.valid;
    }
  });
  float lo[3] = {FLT_MAX, FLT_MAX, FLT_MAX}, hi[3] = {-FLT_MAX, -FLT_MAX, -FLT_MAX};
  std::size_t m = 0;
  for (Part& p : parts) {
    p.offset = m;
    m += p.valid;
    for (int a = 0; a < 3; ++a) {
      lo[a] = std::min(lo[a], p.lo[a]);
      hi[a] = std::max(hi[a], p.hi[a]);
    }
  }
  grid_ = choose_grid(lo, hi, m > 0, min_cell_edge);
  const OctreeGrid g = grid_;

  // Keys of the finite points, compacted in input order.
  point_key_.resize(m);
  order_.resize(m);
  parallel_chunks(workers, n, [&](int t, std::size_t b, std::size_t e) {
    std::size_t o = parts[static_cast<std::size_t>(t)].offset;
    for (std::size_t i = b; i < e; ++i) {
      if (!(std::isfinite(x[i]) && std::isfinite(y[i]) && std::isfinite(z[i]))) continue;
      const CellCoord c = cell_of(g, x[i], y[i], z[i]);
      point_key_[o] = sf_morton_encode(c.x, c.y, c.z);
      order_[o] = static_cast<std::uint32_t>(i);
      ++o;
    }
  });

  radix_sort_pairs(point_key_, order_, scratch_keys_, scratch_idx_, 3 * g.level,
                   worker_count(threads, m));

  // Sorted coordinates and the inverse permutation.
  sx_.resize(m);
  sy_.resize(m);
  sz_.resize(m);
  rank_.assign(n, kNone);
  parallel_chunks(worker_count(threads, m), m, [&](int, std::size_t b, std::size_t e) {
    for (std::size_t s = b; s < e; ++s) {
      const std::uint32_t i = order_[s];
      sx_[s] = x[i];
      sy_[s] = y[i];
      sz_[s] = z[i];
      rank_[i] = static_cast<std::uint32_t>(s);
    }
  });

  // Cell table by one scan of the sorted keys.
  cell_key_.clear();
  cell_start_.clear();
  cell_count_.clear();
  point_cell_.resize(m);
  for (std::size_t s = 0; s < m; ++s) {
    if (s == 0 || point_key_[s] != point_key_[s - 1]) {
      cell_key_.push_back(point_key_[s]);
      cell_start_.push_back(static_cast<std::uint32_t>(s));
      cell_count_.push_back(0u);
    }
    ++cell_count_.back();
    point_cell_[s] = static_cast<std::uint32_t>(cell_key_.size() - 1);
  }
}

std::uint64_t Octree::key_of(float x, float y, float z) const {
  const CellCoord c = cell_of(grid_, x, y, z);
  return sf_morton_encode(c.x, c.y, c.z);
}

std::uint32_t Octree::find_cell(std::uint64_t key) const {
  return lookup(cell_key_, key);
}

void Octree::block_cells(float x, float y, float z, int halfwidth,
                         std::vector<std::uint32_t>& out) const {
  for_each_block_cell(grid_, cell_key_, cell_of(grid_, x, y, z), halfwidth,
                      [&](std::uint32_t ci) { out.push_back(ci); });
}

void Octree::ball(float x, float y, float z, float r, std::vector<std::uint32_t>& out) const {
  const float r2 = r * r;
  for_each_block_cell(grid_, cell_key_, cell_of(grid_, x, y, z), halfwidth_for(r),
                      [&](std::uint32_t ci) {
                        const std::uint32_t b = cell_start_[ci], e = b + cell_count_[ci];
                        for (std::uint32_t s = b; s < e; ++s)
                          if (sf_dist2(x, y, z, sx_[s], sy_[s], sz_[s]) <= r2) out.push_back(s);
                      });
}

void Octree::candidates(float x, float y, float z, int halfwidth,
                        std::vector<std::uint32_t>& out) const {
  for_each_block_cell(grid_, cell_key_, cell_of(grid_, x, y, z), halfwidth, [&](std::uint32_t ci) {
    const std::uint32_t b = cell_start_[ci], e = b + cell_count_[ci];
    for (std::uint32_t s = b; s < e; ++s) out.push_back(s);
  });
}

int Octree::halfwidth_for(float r) const {
  if (!(r > 0.f)) return 1;
  const double w = std::ceil(static_cast<double>(r) * static_cast<double>(grid_.inv_cell) *
                             (1.0 + rounding_margin(grid_.level)));
  if (!(w < static_cast<double>(grid_.dim))) return static_cast<int>(grid_.dim);
  return std::max(1, static_cast<int>(w));
}

}  // namespace simfilter
