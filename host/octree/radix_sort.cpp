// radix_sort.cpp: stable parallel radix sort of the octree's point records by Morton key.
#include <algorithm>
#include <cstring>
#include <thread>

#include "octree/octree_internal.hpp"

namespace simfilter::octree_detail {

int worker_count(int threads, std::size_t n, std::size_t min_per_thread) {
  int t = threads > 0 ? threads : static_cast<int>(std::thread::hardware_concurrency());
  if (t < 1) t = 1;
  const std::size_t by_size =
      std::max<std::size_t>(1, n / std::max<std::size_t>(1, min_per_thread));
  if (static_cast<std::size_t>(t) > by_size) t = static_cast<int>(by_size);
  return t;
}

void parallel_chunks(int workers, std::size_t n,
                     const std::function<void(int, std::size_t, std::size_t)>& fn) {
  if (workers <= 1 || n == 0) {
    fn(0, 0, n);
    return;
  }
  auto bound = [&](int t) {
    return n * static_cast<std::size_t>(t) / static_cast<std::size_t>(workers);
  };
  std::vector<std::thread> pool;
  pool.reserve(static_cast<std::size_t>(workers - 1));
  for (int t = 1; t < workers; ++t) pool.emplace_back([&, t] { fn(t, bound(t), bound(t + 1)); });
  fn(0, 0, bound(1));
  for (auto& th : pool) th.join();
}

namespace {

constexpr int kTopBits = 12;    // digit of the one pass over main memory
constexpr int kLocalBits = 12;  // digits of the in-cache passes
constexpr std::size_t kInsertionMax = 48;

// Stable insertion sort of a short run by key.
void insertion_sort(OctreeSortRecord* r, std::size_t len) {
  for (std::size_t i = 1; i < len; ++i) {
    if (!(r[i].key < r[i - 1].key)) continue;
    const OctreeSortRecord v = r[i];
    std::size_t j = i;
    for (; j > 0 && v.key < r[j - 1].key; --j) r[j] = r[j - 1];
    r[j] = v;
  }
}

// Stable sort of one bucket (records share every key bit at or above `bits`) into `out`, using
// `tmp` as the other half of the ping-pong. counts: scratch of 2^kLocalBits entries.
void sort_bucket(OctreeSortRecord* out, OctreeSortRecord* tmp, std::size_t len, int bits,
                 std::vector<std::uint32_t>& counts) {
  if (len < 2 || bits <= 0) return;
  if (len <= kInsertionMax) {
    insertion_sort(out, len);
    return;
  }
  const int passes = (bits + kLocalBits - 1) / kLocalBits;
  const int digit = (bits + passes - 1) / passes;
  const std::uint64_t mask = (std::uint64_t{1} << digit) - 1u;
  // With an odd number of passes start from tmp so that the last pass lands in out.
  OctreeSortRecord* src = out;
  OctreeSortRecord* dst = tmp;
  if (passes % 2) {
    std::memcpy(tmp, out, len * sizeof(OctreeSortRecord));
    src = tmp;
    dst = out;
  }
  counts.resize(std::size_t{1} << digit);
  for (int p = 0; p < passes; ++p) {
    const int shift = p * digit;
    std::fill(counts.begin(), counts.end(), 0u);
    for (std::size_t i = 0; i < len; ++i) ++counts[(src[i].key >> shift) & mask];
    std::uint32_t sum = 0;
    for (std::uint32_t& c : counts) {
      const std::uint32_t v = c;
      c = sum;
      sum += v;
    }
    for (std::size_t i = 0; i < len; ++i) dst[counts[(src[i].key >> shift) & mask]++] = src[i];
    std::swap(src, dst);
  }
}

}  // namespace

void sort_records(OctreeSortRecord* a, OctreeSortRecord* b, std::size_t n, int key_bits,
                  int workers) {
  if (n == 0) return;
  if (key_bits <= 0 || n < 2) {
    std::memcpy(b, a, n * sizeof(OctreeSortRecord));
    return;
  }
  const int top = std::min(kTopBits, key_bits);
  const int shift = key_bits - top;
  const std::size_t buckets = std::size_t{1} << top;
  const std::uint64_t mask = buckets - 1u;

  // Pass over main memory: a -> b by the top digit. Thread t's records of a digit follow
  // thread t-1's, so the pass is stable for any number of workers.
  std::vector<std::uint32_t> hist(buckets * static_cast<std::size_t>(workers), 0u);
  parallel_chunks(workers, n, [&](int t, std::size_t lo, std::size_t hi) {
    std::uint32_t* h = hist.data() + buckets * static_cast<std::size_t>(t);
    for (std::size_t i = lo; i < hi; ++i) ++h[(a[i].key >> shift) & mask];
  });
  std::vector<std::uint32_t> start(buckets + 1, 0u);
  std::uint32_t sum = 0;
  for (std::size_t d = 0; d < buckets; ++d) {
    start[d] = sum;
    for (int t = 0; t < workers; ++t) {
      std::uint32_t& c = hist[buckets * static_cast<std::size_t>(t) + d];
      const std::uint32_t v = c;
      c = sum;
      sum += v;
    }
  }
  start[buckets] = sum;
  parallel_chunks(workers, n, [&](int t, std::size_t lo, std::size_t hi) {
    std::uint32_t* h = hist.data() + buckets * static_cast<std::size_t>(t);
    for (std::size_t i = lo; i < hi; ++i) b[h[(a[i].key >> shift) & mask]++] = a[i];
  });
  if (shift == 0) return;

  // Each bucket on the remaining bits, in cache; workers take contiguous runs of buckets of
  // about equal size (a worker owns every bucket that starts in its share of [0, n)).
  parallel_chunks(workers, n, [&](int, std::size_t lo, std::size_t hi) {
    std::vector<std::uint32_t> counts;
    const std::size_t d0 = static_cast<std::size_t>(
        std::lower_bound(start.begin(), start.end() - 1, lo) - start.begin());
    for (std::size_t d = d0; d < buckets && start[d] < hi; ++d) {
      if (start[d] < lo) continue;
      sort_bucket(b + start[d], a + start[d], start[d + 1] - start[d], shift, counts);
    }
  });
}

}  // namespace simfilter::octree_detail
