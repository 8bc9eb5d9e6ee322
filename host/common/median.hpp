// median.hpp: the median of a sample (the mean of the two middle values for an even count).
#pragma once
#include <algorithm>
#include <cstddef>
#include <vector>

namespace simfilter {

/// Median of `values` (reordered in place); 0 for an empty sample.
template <class T>
double median(std::vector<T>& values) {
  if (values.empty()) return 0.0;
  const std::size_t mid = (values.size() - 1) / 2;
  std::nth_element(values.begin(), values.begin() + static_cast<std::ptrdiff_t>(mid), values.end());
  double m = values[mid];
  if (values.size() % 2 == 0) {
    const T hi =
        *std::min_element(values.begin() + static_cast<std::ptrdiff_t>(mid) + 1, values.end());
    m = 0.5 * (m + static_cast<double>(hi));
  }
  return m;
}

}  // namespace simfilter
