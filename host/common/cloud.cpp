// cloud.cpp: PointCloud and Attribute helpers.
#include <algorithm>
#include <cmath>
#include <limits>
#include <simfilter/cloud.hpp>
#include <stdexcept>

#include "common/scalar.hpp"

namespace simfilter {

std::size_t scalar_size(ScalarType t) {
  switch (t) {
    case ScalarType::Int8:
    case ScalarType::UInt8:
      return 1;
    case ScalarType::Int16:
    case ScalarType::UInt16:
      return 2;
    case ScalarType::Int32:
    case ScalarType::UInt32:
    case ScalarType::Float32:
      return 4;
    case ScalarType::Int64:
    case ScalarType::UInt64:
    case ScalarType::Float64:
      return 8;
  }
  return 1;
}

const char* scalar_name(ScalarType t) {
  switch (t) {
    case ScalarType::Int8:
      return "int8";
    case ScalarType::UInt8:
      return "uint8";
    case ScalarType::Int16:
      return "int16";
    case ScalarType::UInt16:
      return "uint16";
    case ScalarType::Int32:
      return "int32";
    case ScalarType::UInt32:
      return "uint32";
    case ScalarType::Int64:
      return "int64";
    case ScalarType::UInt64:
      return "uint64";
    case ScalarType::Float32:
      return "float32";
    case ScalarType::Float64:
      return "float64";
  }
  return "?";
}

namespace {
template <class T>
T load(const std::uint8_t* p) {
  T v;
  std::memcpy(&v, p, sizeof(T));
  return v;
}
template <class T>
void store_clamped(std::uint8_t* p, double v) {
  T out;
  if constexpr (std::is_floating_point_v<T>) {
    out = static_cast<T>(v);
  } else {
    if (std::isnan(v)) v = 0.0;
    const double lo = static_cast<double>(std::numeric_limits<T>::lowest());
    const double hi = static_cast<double>(std::numeric_limits<T>::max());
    v = std::round(v);
    out = v <= lo ? std::numeric_limits<T>::lowest()
                  : (v >= hi ? std::numeric_limits<T>::max() : static_cast<T>(v));
  }
  std::memcpy(p, &out, sizeof(T));
}
}  // namespace

double scalar_to_double(ScalarType t, const std::uint8_t* p) {
  switch (t) {
    case ScalarType::Int8:
      return load<std::int8_t>(p);
    case ScalarType::UInt8:
      return load<std::uint8_t>(p);
    case ScalarType::Int16:
      return load<std::int16_t>(p);
    case ScalarType::UInt16:
      return load<std::uint16_t>(p);
    case ScalarType::Int32:
      return load<std::int32_t>(p);
    case ScalarType::UInt32:
      return load<std::uint32_t>(p);
    case ScalarType::Int64:
      return static_cast<double>(load<std::int64_t>(p));
    case ScalarType::UInt64:
      return static_cast<double>(load<std::uint64_t>(p));
    case ScalarType::Float32:
      return load<float>(p);
    case ScalarType::Float64:
      return load<double>(p);
  }
  return 0.0;
}

void store_scalar(ScalarType t, double v, std::uint8_t* p) {
  switch (t) {
    case ScalarType::Int8:
      store_clamped<std::int8_t>(p, v);
      break;
    case ScalarType::UInt8:
      store_clamped<std::uint8_t>(p, v);
      break;
    case ScalarType::Int16:
      store_clamped<std::int16_t>(p, v);
      break;
    case ScalarType::UInt16:
      store_clamped<std::uint16_t>(p, v);
      break;
    case ScalarType::Int32:
      store_clamped<std::int32_t>(p, v);
      break;
    case ScalarType::UInt32:
      store_clamped<std::uint32_t>(p, v);
      break;
    case ScalarType::Int64:
      store_clamped<std::int64_t>(p, v);
      break;
    case ScalarType::UInt64:
      store_clamped<std::uint64_t>(p, v);
      break;
    case ScalarType::Float32:
      store_clamped<float>(p, v);
      break;
    case ScalarType::Float64:
      store_clamped<double>(p, v);
      break;
  }
}

double Attribute::get(std::size_t i) const {
  return scalar_to_double(type, bytes.data() + i * scalar_size(type));
}

void Attribute::set(std::size_t i, double v) {
  store_scalar(type, v, bytes.data() + i * scalar_size(type));
}

bool PointCloud::valid(std::size_t i) const {
  return std::isfinite(x[i]) && std::isfinite(y[i]) && std::isfinite(z[i]);
}

std::size_t PointCloud::count_invalid() const {
  std::size_t c = 0;
  for (std::size_t i = 0; i < size(); ++i) c += valid(i) ? 0 : 1;
  return c;
}

double PointCloud::absolute(std::size_t i, int axis) const {
  const float v = axis == 0 ? x[i] : (axis == 1 ? y[i] : z[i]);
  return origin[axis] + static_cast<double>(v);
}

Attribute* PointCloud::find(const std::string& name) {
  for (auto& a : attributes)
    if (a.name == name) return &a;
  return nullptr;
}

const Attribute* PointCloud::find(const std::string& name) const {
  for (const auto& a : attributes)
    if (a.name == name) return &a;
  return nullptr;
}

Attribute& PointCloud::put(Attribute a) {
  if (Attribute* old = find(a.name)) return *old = std::move(a);
  attributes.push_back(std::move(a));
  return attributes.back();
}

void PointCloud::resize(std::size_t n) {
  x.resize(n, 0.f);
  y.resize(n, 0.f);
  z.resize(n, 0.f);
  for (auto& a : attributes) a.bytes.resize(n * scalar_size(a.type), 0);
}

void PointCloud::recentre() {
  double lo[3] = {INFINITY, INFINITY, INFINITY}, hi[3] = {-INFINITY, -INFINITY, -INFINITY};
  for (std::size_t i = 0; i < size(); ++i) {
    if (!valid(i)) continue;
    for (int a = 0; a < 3; ++a) {
      const double v = absolute(i, a);
      lo[a] = std::min(lo[a], v);
      hi[a] = std::max(hi[a], v);
    }
  }
  std::array<double, 3> c{0.0, 0.0, 0.0};
  for (int a = 0; a < 3; ++a)
    if (lo[a] <= hi[a]) c[a] = 0.5 * (lo[a] + hi[a]);
  for (std::size_t i = 0; i < size(); ++i) {
    x[i] = static_cast<float>(absolute(i, 0) - c[0]);
    y[i] = static_cast<float>(absolute(i, 1) - c[1]);
    z[i] = static_cast<float>(absolute(i, 2) - c[2]);
  }
  origin = c;
}

PointCloud make_cloud(const std::vector<double>& x, const std::vector<double>& y,
                      const std::vector<double>& z) {
  if (x.size() != y.size() || x.size() != z.size())
    throw std::invalid_argument("make_cloud: x, y, z sizes differ");
  PointCloud c;
  c.x.resize(x.size());
  c.y.resize(x.size());
  c.z.resize(x.size());
  double lo[3] = {INFINITY, INFINITY, INFINITY}, hi[3] = {-INFINITY, -INFINITY, -INFINITY};
  const std::vector<double>* v[3] = {&x, &y, &z};
  for (std::size_t i = 0; i < x.size(); ++i) {
    if (!(std::isfinite(x[i]) && std::isfinite(y[i]) && std::isfinite(z[i]))) continue;
    for (int a = 0; a < 3; ++a) {
      lo[a] = std::min(lo[a], (*v[a])[i]);
      hi[a] = std::max(hi[a], (*v[a])[i]);
    }
  }
  for (int a = 0; a < 3; ++a) c.origin[a] = lo[a] <= hi[a] ? 0.5 * (lo[a] + hi[a]) : 0.0;
  for (std::size_t i = 0; i < x.size(); ++i) {
    c.x[i] = static_cast<float>(x[i] - c.origin[0]);
    c.y[i] = static_cast<float>(y[i] - c.origin[1]);
    c.z[i] = static_cast<float>(z[i] - c.origin[2]);
  }
  return c;
}

}  // namespace simfilter
