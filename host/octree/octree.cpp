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

namespace {
// The grid of the given level whose cell edge is the smallest float h >= want that keeps the
// rounding margin and h * (1 / h) == 1, or false when 2^level such cells cannot cover extent.
bool exact_edge_grid(double want, double extent, double rr, int level, OctreeGrid& g) {
  if (!(want <= static_cast<double>(FLT_MAX))) return false;
  float h = static_cast<float>(want);
  if (static_cast<double>(h) < want) h = std::nextafter(h, FLT_MAX);
  if (!(h >= FLT_MIN)) h = FLT_MIN;
  for (int tries = 0; tries < 64 && h < FLT_MAX; ++tries, h = std::nextafter(h, FLT_MAX)) {
    const float inv = 1.0f / h;
    if (h * inv != 1.0f || !edge_fits(rr, inv, level)) continue;
    if (std::ldexp(static_cast<double>(h), level) < extent) return false;
    g.level = level;
    g.cell = h;
    g.inv_cell = inv;
    g.dim = 1u << level;
    return true;
  }
  return false;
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

  // The cell edge tracks r: h = r (1 + margin) at the shallowest level whose 2^level cells
  // cover the box, so h / r is the same at every cloud size (a power-of-two split of the box
  // would leave h / r anywhere in [1, 2), and the candidate block would grow with (h / r)^2).
  if (edge > 0.f && rr > 0.0) {
    for (int level = 0; level <= SF_MORTON_MAX_LEVEL; ++level) {
      const double want = rr * (1.0 + 2.0 * rounding_margin(level));
      if (std::ldexp(want, level) * (1.0 + 0x1p-20) < static_cast<double>(edge)) continue;
      if (!exact_edge_grid(want, static_cast<double>(edge), rr, level, g)) continue;
      // The grid is centred on the box (its cube is up to twice the box), so that a symmetry of
      // the box maps cells onto cells as the box-sized cube of a power-of-two split did. Cell
      // coordinates clamp, so a point an ulp outside the cube still lands in a border cell.
      const double half = 0.5 * std::ldexp(static_cast<double>(g.cell), level);
      for (int a = 0; a < 3; ++a) {
        const double mid = 0.5 * (static_cast<double>(lo[a]) + static_cast<double>(hi[a]));
        float m = static_cast<float>(mid - half);
        if (static_cast<double>(m) > mid - half) m = std::nextafter(m, -FLT_MAX);
        g.min[a] = std::min(m, lo[a]);
      }
      return g;
    }
  }
  // r = 0, or r too small for 2^21 cells to cover the box: the deepest level with h >= r.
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

}  // namespace

// Calls fn(cell index) for every non-empty cell of the box of cells lo..hi (inclusive), in
// canonical order: z outermost, then y, then x, each ascending.
template <class Fn>
void Octree::for_each_cell_in(const std::uint32_t lo[3], const std::uint32_t hi[3],
                              const Fn& fn) const {
  if (cell_key_.empty()) return;
  for (std::uint32_t cz = lo[2]; cz <= hi[2]; ++cz)
    for (std::uint32_t cy = lo[1]; cy <= hi[1]; ++cy) {
      const sf_ulong yz = sf_morton_encode(0u, cy, cz);
      std::uint32_t prev = kNone;
      for (std::uint32_t cx = lo[0]; cx <= hi[0]; ++cx) {
        const std::uint64_t key = yz | sf_morton_spread(cx);
        // For odd cx the key is the previous one plus 1: its cell, if any, is the next entry.
        std::uint32_t ci;
        if ((cx & 1u) && prev != kNone)
          ci = (prev + 1 < cell_key_.size() && cell_key_[prev + 1] == key) ? prev + 1 : kNone;
        else
          ci = find_cell(key);
        if (ci != kNone) fn(ci);
        prev = ci;
      }
    }
}

namespace {

// The box of cells of the block of half-width w around the cell of a position, clipped.
void block_box(const OctreeGrid& g, float x, float y, float z, int w, std::uint32_t lo[3],
               std::uint32_t hi[3]) {
  const CellCoord c = cell_of(g, x, y, z);
  const std::uint32_t cc[3] = {c.x, c.y, c.z};
  const std::uint32_t hw = static_cast<std::uint32_t>(std::max(0, w));
  for (int a = 0; a < 3; ++a) {
    lo[a] = cc[a] > hw ? cc[a] - hw : 0u;
    hi[a] = (g.dim - 1u - cc[a]) > hw ? cc[a] + hw : g.dim - 1u;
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

  // Records (key, index, position) of the finite points, compacted in input order, sorted by
  // key (stable), then split into the sorted arrays. Carrying the positions through the sort
  // keeps every pass sequential; gathering them afterwards by index would miss cache per point.
  sort_a_.resize(m);
  sort_b_.resize(m);
  OctreeSortRecord* ra = sort_a_.data();
  parallel_chunks(workers, n, [&](int t, std::size_t b, std::size_t e) {
    std::size_t o = parts[static_cast<std::size_t>(t)].offset;
    for (std::size_t i = b; i < e; ++i) {
      if (!(std::isfinite(x[i]) && std::isfinite(y[i]) && std::isfinite(z[i]))) continue;
      const CellCoord c = cell_of(g, x[i], y[i], z[i]);
      ra[o++] = {sf_morton_encode(c.x, c.y, c.z), static_cast<std::uint32_t>(i), x[i], y[i], z[i]};
    }
  });
  const int sort_workers = worker_count(threads, m);
  sort_records(sort_a_.data(), sort_b_.data(), m, 3 * g.level, sort_workers);

  point_key_.resize(m);
  order_.resize(m);
  sx_.resize(m);
  sy_.resize(m);
  sz_.resize(m);
  rank_.assign(n, kNone);
  const OctreeSortRecord* rb = sort_b_.data();
  parallel_chunks(sort_workers, m, [&](int, std::size_t b, std::size_t e) {
    for (std::size_t s = b; s < e; ++s) {
      const OctreeSortRecord& r = rb[s];
      point_key_[s] = r.key;
      order_[s] = r.index;
      sx_[s] = r.x;
      sy_[s] = r.y;
      sz_[s] = r.z;
      rank_[r.index] = static_cast<std::uint32_t>(s);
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

  // Directory of a coarser level: for each coarse cell, the range of the cell table inside it
  // (the table is Morton-sorted, so that range is contiguous). The coarse level is the deepest
  // whose dense table has at most about two entries per non-empty cell, so a lookup is one
  // small, cache-friendly search instead of a binary search of the whole table.
  int coarse = g.level;
  while (coarse > 0 && (std::size_t{1} << (3 * coarse)) > 2 * cell_key_.size() + 64) --coarse;
  coarse_shift_ = 3 * (g.level - coarse);
  const std::size_t ncoarse = std::size_t{1} << (3 * coarse);
  coarse_start_.resize(ncoarse + 1);
  std::size_t ci = 0;
  for (std::size_t c = 0; c <= ncoarse; ++c) {
    while (ci < cell_key_.size() && (cell_key_[ci] >> coarse_shift_) < c) ++ci;
    coarse_start_[c] = static_cast<std::uint32_t>(ci);
  }
}

void Octree::release_scratch() {
  std::vector<OctreeSortRecord>().swap(sort_a_);
  std::vector<OctreeSortRecord>().swap(sort_b_);
}

std::uint64_t Octree::key_of(float x, float y, float z) const {
  const CellCoord c = cell_of(grid_, x, y, z);
  return sf_morton_encode(c.x, c.y, c.z);
}

std::uint32_t Octree::find_cell(std::uint64_t key) const {
  const std::uint64_t c = key >> coarse_shift_;
  // c >= size - 1, not c + 1 >= size: a key of all ones (no cell's) must not wrap c + 1 to 0.
  if (cell_key_.empty() || c >= coarse_start_.size() - 1) return kNone;
  const std::uint64_t* k = cell_key_.data();
  std::uint32_t lo = coarse_start_[c], hi = coarse_start_[c + 1];
  const std::uint32_t end = hi;
  while (hi - lo > 8) {  // the first key >= key stays in [lo, hi]
    const std::uint32_t mid = lo + (hi - lo) / 2;
    if (k[mid] < key)
      lo = mid + 1;
    else
      hi = mid;
  }
  for (; lo < end; ++lo)
    if (k[lo] >= key) return k[lo] == key ? lo : kNone;
  return kNone;
}

void Octree::block_cells(float x, float y, float z, int halfwidth,
                         std::vector<std::uint32_t>& out) const {
  std::uint32_t lo[3], hi[3];
  block_box(grid_, x, y, z, halfwidth, lo, hi);
  for_each_cell_in(lo, hi, [&](std::uint32_t ci) { out.push_back(ci); });
}

void Octree::ball(float x, float y, float z, float r, std::vector<std::uint32_t>& out) const {
  const float r2 = r * r;
  // Only the cells that the box [p - r', p + r'] touches: r' exceeds r by more than the float
  // rounding of the distance test, and cell coordinates are monotone in the position, so every
  // q with sf_dist2(p, q) <= r * r lies in them. The result equals a scan of the whole
  // halfwidth_for(r) block in canonical order, since cells are visited in the same order.
  const float rr = std::fabs(r) * (1.0f + 0x1p-20f);
  const float p[3] = {x, y, z};
  std::uint32_t lo[3], hi[3];
  for (int a = 0; a < 3; ++a) {
    lo[a] = sf_cell_coord(p[a] - rr, grid_.min[a], grid_.inv_cell, grid_.dim);
    hi[a] = sf_cell_coord(p[a] + rr, grid_.min[a], grid_.inv_cell, grid_.dim);
  }
  // Local pointers (out's writes cannot alias them) and a branch-free append: every slot is
  // written, the end advances only for points inside.
  const float* px = sx_.data();
  const float* py = sy_.data();
  const float* pz = sz_.data();
  const std::uint32_t* start = cell_start_.data();
  const std::uint32_t* count = cell_count_.data();
  for_each_cell_in(lo, hi, [&](std::uint32_t ci) {
    const std::uint32_t b = start[ci], e = b + count[ci];
    const std::size_t o = out.size();
    out.resize(o + (e - b));
    std::uint32_t* w = out.data() + o;
    std::uint32_t* const w0 = w;
    for (std::uint32_t s = b; s < e; ++s) {
      *w = s;
      w += sf_dist2(x, y, z, px[s], py[s], pz[s]) <= r2 ? 1 : 0;
    }
    out.resize(o + static_cast<std::size_t>(w - w0));
  });
}

void Octree::candidates(float x, float y, float z, int halfwidth,
                        std::vector<std::uint32_t>& out) const {
  std::uint32_t lo[3], hi[3];
  block_box(grid_, x, y, z, halfwidth, lo, hi);
  for_each_cell_in(lo, hi, [&](std::uint32_t ci) {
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
