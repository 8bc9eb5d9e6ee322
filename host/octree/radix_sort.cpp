// radix_sort.cpp: stable parallel LSD radix sort of (Morton key, index) pairs for the octree build.
#include <algorithm>
#include <array>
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

constexpr int kMaxDigitBits = 12;

// One stable counting pass of `src` into `dst` on digit (shift, mask); Item is the element type
// and key_of extracts the key from (array, position).
template <class Item, class Key, class Move>
void radix_pass(std::size_t n, int workers, int shift, std::uint32_t mask, const Key& key_of,
                const Move& move, std::vector<std::uint32_t>& hist) {
  const std::size_t buckets = static_cast<std::size_t>(mask) + 1;
  hist.assign(buckets * static_cast<std::size_t>(workers), 0u);
  parallel_chunks(workers, n, [&](int t, std::size_t b, std::size_t e) {
    std::uint32_t* h = hist.data() + buckets * static_cast<std::size_t>(t);
    for (std::size_t i = b; i < e; ++i) ++h[(key_of(i) >> shift) & mask];
  });
  // Exclusive prefix over (digit, thread): thread t's items of a digit follow thread t-1's,
  // which keeps the sort stable for any number of workers.
  std::uint32_t sum = 0;
  for (std::size_t d = 0; d < buckets; ++d)
    for (int t = 0; t < workers; ++t) {
      std::uint32_t& c = hist[buckets * static_cast<std::size_t>(t) + d];
      const std::uint32_t v = c;
      c = sum;
      sum += v;
    }
  parallel_chunks(workers, n, [&](int t, std::size_t b, std::size_t e) {
    std::uint32_t* h = hist.data() + buckets * static_cast<std::size_t>(t);
    for (std::size_t i = b; i < e; ++i) move(i, h[(key_of(i) >> shift) & mask]++);
  });
}

}  // namespace

void radix_sort_pairs(std::vector<std::uint64_t>& keys, std::vector<std::uint32_t>& vals,
                      std::vector<std::uint64_t>& tmp_keys, std::vector<std::uint32_t>& tmp_vals,
                      int key_bits, int workers) {
  const std::size_t n = keys.size();
  if (key_bits <= 0 || n < 2) return;
  const int passes = (key_bits + kMaxDigitBits - 1) / kMaxDigitBits;
  const int digit = (key_bits + passes - 1) / passes;
  const std::uint32_t mask = (1u << digit) - 1u;
  std::vector<std::uint32_t> hist;
  tmp_keys.resize(n);

  if (key_bits <= 32) {
    // Pack (key << 32 | value) so each pass moves 8 bytes instead of 12.
    parallel_chunks(workers, n, [&](int, std::size_t b, std::size_t e) {
      for (std::size_t i = b; i < e; ++i) keys[i] = (keys[i] << 32) | vals[i];
    });
    for (int p = 0; p < passes; ++p) {
      const std::uint64_t* src = keys.data();
      std::uint64_t* dst = tmp_keys.data();
      radix_pass<std::uint64_t>(
          n, workers, 32 + p * digit, mask, [src](std::size_t i) { return src[i]; },
          [src, dst](std::size_t i, std::uint32_t to) { dst[to] = src[i]; }, hist);
      keys.swap(tmp_keys);
    }
    parallel_chunks(workers, n, [&](int, std::size_t b, std::size_t e) {
      for (std::size_t i = b; i < e; ++i) {
        vals[i] = static_cast<std::uint32_t>(keys[i]);
        keys[i] >>= 32;
      }
    });
    return;
  }

  tmp_vals.resize(n);
  for (int p = 0; p < passes; ++p) {
    const std::uint64_t* sk = keys.data();
    const std::uint32_t* sv = vals.data();
    std::uint64_t* dk = tmp_keys.data();
    std::uint32_t* dv = tmp_vals.data();
    radix_pass<std::uint64_t>(
        n, workers, p * digit, mask, [sk](std::size_t i) { return sk[i]; },
        [sk, sv, dk, dv](std::size_t i, std::uint32_t to) {
          dk[to] = sk[i];
          dv[to] = sv[i];
        },
        hist);
    keys.swap(tmp_keys);
    vals.swap(tmp_vals);
  }
}

}  // namespace simfilter::octree_detail
