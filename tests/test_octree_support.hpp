// test_octree_support.hpp: brute-force references and invariants the octree tests compare against.
#pragma once
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <random>
#include <simfilter/octree.hpp>
#include <string>
#include <tuple>
#include <vector>

#include "common/sf_morton.h"

namespace octree_check {

struct Points {
  std::vector<float> x, y, z;
  std::size_t size() const { return x.size(); }
  void add(float a, float b, float c) {
    x.push_back(a);
    y.push_back(b);
    z.push_back(c);
  }
};

inline bool finite_at(const Points& p, std::size_t i) {
  return std::isfinite(p.x[i]) && std::isfinite(p.y[i]) && std::isfinite(p.z[i]);
}

// Canonical order of a set of sorted slots: cell z, cell y, cell x, then slot.
inline void canonical_sort(const simfilter::Octree& oct, std::vector<std::uint32_t>& slots) {
  const auto& keys = oct.point_keys();
  std::sort(slots.begin(), slots.end(), [&](std::uint32_t a, std::uint32_t b) {
    const auto ka = std::make_tuple(sf_morton_decode_z(keys[a]), sf_morton_decode_y(keys[a]),
                                    sf_morton_decode_x(keys[a]), a);
    const auto kb = std::make_tuple(sf_morton_decode_z(keys[b]), sf_morton_decode_y(keys[b]),
                                    sf_morton_decode_x(keys[b]), b);
    return ka < kb;
  });
}

// Ball by brute force over every input point, as sorted slots in canonical order.
inline std::vector<std::uint32_t> brute_ball(const simfilter::Octree& oct, const Points& p,
                                             float qx, float qy, float qz, float r) {
  std::vector<std::uint32_t> out;
  const float r2 = r * r;
  for (std::size_t i = 0; i < p.size(); ++i) {
    if (!finite_at(p, i)) continue;
    if (sf_dist2(qx, qy, qz, p.x[i], p.y[i], p.z[i]) <= r2) out.push_back(oct.rank()[i]);
  }
  canonical_sort(oct, out);
  return out;
}

// Candidates by brute force: every indexed point whose cell is within w of the query's cell.
inline std::vector<std::uint32_t> brute_candidates(const simfilter::Octree& oct, const Points& p,
                                                   float qx, float qy, float qz, int w) {
  const simfilter::OctreeGrid& g = oct.grid();
  auto cc = [&](float v, int a) {
    return static_cast<long long>(sf_cell_coord(v, g.min[a], g.inv_cell, g.dim));
  };
  const long long cx = cc(qx, 0), cy = cc(qy, 1), cz = cc(qz, 2);
  std::vector<std::uint32_t> out;
  for (std::size_t i = 0; i < p.size(); ++i) {
    if (!finite_at(p, i)) continue;
    if (std::llabs(cc(p.x[i], 0) - cx) <= w && std::llabs(cc(p.y[i], 1) - cy) <= w &&
        std::llabs(cc(p.z[i], 2) - cz) <= w)
      out.push_back(oct.rank()[i]);
  }
  canonical_sort(oct, out);
  return out;
}

// Structural invariants of a built octree against its input.
inline void expect_consistent(const simfilter::Octree& oct, const Points& p) {
  std::size_t valid = 0;
  for (std::size_t i = 0; i < p.size(); ++i) valid += finite_at(p, i) ? 1 : 0;
  ASSERT_EQ(oct.num_input(), p.size());
  ASSERT_EQ(oct.num_points(), valid);
  const auto& order = oct.order();
  const auto& rank = oct.rank();
  const auto& keys = oct.point_keys();
  for (std::size_t i = 0; i < p.size(); ++i) {
    if (!finite_at(p, i)) {
      ASSERT_EQ(rank[i], simfilter::Octree::kNone) << "invalid point " << i << " indexed";
      continue;
    }
    ASSERT_LT(rank[i], valid);
    ASSERT_EQ(order[rank[i]], i);
    ASSERT_EQ(oct.sorted_x()[rank[i]], p.x[i]);
    ASSERT_EQ(oct.sorted_y()[rank[i]], p.y[i]);
    ASSERT_EQ(oct.sorted_z()[rank[i]], p.z[i]);
    ASSERT_EQ(keys[rank[i]], oct.key_of(p.x[i], p.y[i], p.z[i]));
  }
  for (std::size_t s = 1; s < valid; ++s) {
    ASSERT_LE(keys[s - 1], keys[s]) << "keys not sorted at slot " << s;
    if (keys[s - 1] == keys[s]) {
      ASSERT_LT(order[s - 1], order[s]) << "sort not stable at " << s;
    }
  }
  std::size_t total = 0;
  for (std::size_t c = 0; c < oct.num_cells(); ++c) {
    if (c > 0) {
      ASSERT_LT(oct.cell_keys()[c - 1], oct.cell_keys()[c]);
    }
    ASSERT_GT(oct.cell_count()[c], 0u);
    ASSERT_EQ(oct.cell_start()[c], total);
    for (std::uint32_t s = oct.cell_start()[c]; s < oct.cell_start()[c] + oct.cell_count()[c];
         ++s) {
      ASSERT_EQ(keys[s], oct.cell_keys()[c]);
      ASSERT_EQ(oct.point_cell()[s], c);
    }
    ASSERT_EQ(oct.find_cell(oct.cell_keys()[c]), c);
    total += oct.cell_count()[c];
  }
  ASSERT_EQ(total, valid);
  // find_cell of keys near and between the table's keys agrees with a plain binary search.
  const auto& ck = oct.cell_keys();
  for (std::size_t c = 0; c < ck.size(); c += 1 + ck.size() / 500) {
    for (std::uint64_t key : {ck[c] - 1, ck[c] + 1, ck[c] + 2, ck[c] ^ 4u, ck[c] ^ 7u}) {
      const auto it = std::lower_bound(ck.begin(), ck.end(), key);
      const std::uint32_t want = (it != ck.end() && *it == key)
                                     ? static_cast<std::uint32_t>(it - ck.begin())
                                     : simfilter::Octree::kNone;
      ASSERT_EQ(oct.find_cell(key), want) << "key " << key;
    }
  }
}

// Ball and candidate queries at `queries` positions equal brute force (same sets, same order).
inline void expect_queries_match(const simfilter::Octree& oct, const Points& p,
                                 const Points& queries, float r, const std::string& what) {
  std::vector<std::uint32_t> got;
  std::size_t nonempty = 0;
  for (std::size_t q = 0; q < queries.size(); ++q) {
    const float qx = queries.x[q], qy = queries.y[q], qz = queries.z[q];
    got.clear();
    oct.ball(qx, qy, qz, r, got);
    const auto want = brute_ball(oct, p, qx, qy, qz, r);
    ASSERT_EQ(got, want) << what << ": ball " << q << " at (" << qx << ", " << qy << ", " << qz
                         << ") r=" << r;
    nonempty += want.empty() ? 0 : 1;
    for (int w = 1; w <= 2; ++w) {
      got.clear();
      oct.candidates(qx, qy, qz, w, got);
      ASSERT_EQ(got, brute_candidates(oct, p, qx, qy, qz, w))
          << what << ": candidates " << q << " halfwidth " << w;
    }
  }
  (void)nonempty;
}

inline Points uniform_cube(std::size_t n, std::uint32_t seed, float lo = -1.f, float hi = 1.f) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(lo, hi);
  Points p;
  for (std::size_t i = 0; i < n; ++i) {
    const float a = u(rng), b = u(rng), c = u(rng);
    p.add(a, b, c);
  }
  return p;
}

// Every `step`-th point of p, as queries.
inline Points every(const Points& p, std::size_t step) {
  Points q;
  for (std::size_t i = 0; i < p.size(); i += std::max<std::size_t>(1, step))
    q.add(p.x[i], p.y[i], p.z[i]);
  return q;
}

}  // namespace octree_check
