// octree_internal.hpp: pieces of the octree build exposed to the tests and benchmarks (not public
// API).
#pragma once
#include <cstddef>
#include <cstdint>
#include <functional>
#include <simfilter/octree.hpp>
#include <vector>

namespace simfilter::octree_detail {

/// Number of worker threads for `threads` (0 = all hardware threads) and n items: at least 1,
/// and no more than one per `min_per_thread` items so small inputs stay single-threaded.
int worker_count(int threads, std::size_t n, std::size_t min_per_thread = 1u << 16);

/// Run fn(t, begin, end) on `workers` contiguous chunks of [0, n), chunk t on thread t
/// (chunk 0 on the caller). Chunk bounds depend only on n and workers.
void parallel_chunks(int workers, std::size_t n,
                     const std::function<void(int, std::size_t, std::size_t)>& fn);

/// The grid whose cell edge is r with a small safety margin (see rounding_margin), at the
/// shallowest level (<= 21) whose cells cover a cube of edge max(extent) anchored at lo; r = 0
/// or too small for 21 levels: the deepest level with an edge >= r. any = false: no finite point.
/// Degenerate boxes (flat, line, point) take the largest extent; a zero extent gives level 0 with a
/// cell of edge max(r, 1) (scaled by the margin).
OctreeGrid choose_grid(const float lo[3], const float hi[3], bool any, float r);

/// Relative margin by which the cell edge must exceed r at a level so that two points closer
/// than r (in float arithmetic) never have cell coordinates more than one cell apart: the
/// float rounding of (p - min) * inv_cell is below 2^(level-22) cells.
double rounding_margin(int level);

/// Stable sort of records by the low key_bits bits of their keys, using up to `workers`
/// threads: one parallel counting pass on the top (up to 12) bits from a into b, then each
/// bucket, now small enough to sit in cache, sorted on the remaining bits (LSD counting passes,
/// insertion sort for tiny buckets). a and b hold n records; the result is in b, a is scratch.
void sort_records(OctreeSortRecord* a, OctreeSortRecord* b, std::size_t n, int key_bits,
                  int workers);

}  // namespace simfilter::octree_detail
