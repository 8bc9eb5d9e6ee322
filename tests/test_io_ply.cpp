// test_io_ply.cpp: PLY round trips (every encoding x every scalar type, special values) and
// the real PLY files of the data folder.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <simfilter/io.hpp>

#include "io/formats.hpp"
#include "support/test_support.hpp"

namespace fs = std::filesystem;
using namespace simfilter;

namespace {

template <class T>
std::vector<T> special_values() {
  using L = std::numeric_limits<T>;
  std::vector<T> v = {L::lowest(), L::max(), T(0), T(1), L::min()};
  if constexpr (std::is_floating_point_v<T>) {
    v.push_back(T(-0.0));
    v.push_back(L::denorm_min());
    v.push_back(L::min() / T(3));  // another denormal
    v.push_back(L::quiet_NaN());
    v.push_back(L::infinity());
    v.push_back(-L::infinity());
    v.push_back(T(0.1));
  } else {
    v.push_back(T(L::max() / 3));
  }
  return v;
}

template <class T>
Attribute make_attr(const std::string& name, ScalarType t, std::size_t n) {
  auto vals = special_values<T>();
  Attribute a;
  a.name = name;
  a.type = t;
  a.bytes.resize(n * sizeof(T));
  for (std::size_t i = 0; i < n; ++i)
    std::memcpy(a.bytes.data() + i * sizeof(T), &vals[i % vals.size()], sizeof(T));
  return a;
}

bool same_bits_or_nan(double a, double b) {
  if (std::isnan(a) && std::isnan(b)) return true;
  return std::memcmp(&a, &b, 8) == 0;
}

/// A cloud with double coordinates full of special values and one attribute of every type.
PointCloud special_cloud() {
  auto dv = special_values<double>();
  // Keep coordinates finite-or-NaN mixtures but include -0.0, denormals, huge and tiny values.
  std::vector<double> xs, ys, zs;
  for (std::size_t i = 0; i < 24; ++i) {
    xs.push_back(dv[i % dv.size()]);
    ys.push_back(0.5 * static_cast<double>(i) - 3.0);
    zs.push_back(i % 5 == 0 ? -0.0 : 1e-300 * static_cast<double>(i));
  }
  PointCloud c;
  const std::size_t n = xs.size();
  io::set_positions(c, std::move(xs), std::move(ys), std::move(zs));
  c.attributes.push_back(make_attr<std::int8_t>("a_int8", ScalarType::Int8, n));
  c.attributes.push_back(make_attr<std::uint8_t>("a_uint8", ScalarType::UInt8, n));
  c.attributes.push_back(make_attr<std::int16_t>("a_int16", ScalarType::Int16, n));
  c.attributes.push_back(make_attr<std::uint16_t>("a_uint16", ScalarType::UInt16, n));
  c.attributes.push_back(make_attr<std::int32_t>("a_int32", ScalarType::Int32, n));
  c.attributes.push_back(make_attr<std::uint32_t>("a_uint32", ScalarType::UInt32, n));
  c.attributes.push_back(make_attr<std::int64_t>("a_int64", ScalarType::Int64, n));
  c.attributes.push_back(make_attr<std::uint64_t>("a_uint64", ScalarType::UInt64, n));
  c.attributes.push_back(make_attr<float>("a_float32", ScalarType::Float32, n));
  c.attributes.push_back(make_attr<double>("a_float64", ScalarType::Float64, n));
  return c;
}

void expect_same_cloud(const PointCloud& a, const PointCloud& b, const std::string& what) {
  SCOPED_TRACE(what);
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i)
    for (int ax = 0; ax < 3; ++ax) {
      const double va = io::output_coord(a, i, ax), vb = io::output_coord(b, i, ax);
      EXPECT_TRUE(same_bits_or_nan(va, vb))
          << "point " << i << " axis " << ax << ": " << va << " vs " << vb;
    }
  ASSERT_EQ(a.attributes.size(), b.attributes.size());
  for (std::size_t k = 0; k < a.attributes.size(); ++k) {
    const Attribute& x = a.attributes[k];
    const Attribute& y = b.attributes[k];
    EXPECT_EQ(x.name, y.name);
    ASSERT_EQ(x.type, y.type) << x.name;
    ASSERT_EQ(x.bytes.size(), y.bytes.size()) << x.name;
    const std::size_t s = scalar_size(x.type);
    for (std::size_t i = 0; i < x.count(); ++i) {
      if (io::is_float_type(x.type) && std::isnan(x.get(i)) && std::isnan(y.get(i))) continue;
      EXPECT_EQ(0, std::memcmp(x.bytes.data() + i * s, y.bytes.data() + i * s, s))
          << x.name << " point " << i << ": " << x.get(i) << " vs " << y.get(i);
    }
  }
}

}  // namespace

TEST(PlyRoundTrip, EveryEncodingEveryScalarTypeExact) {
  const PointCloud c = special_cloud();
  for (const char* enc : {"ascii", "binary_little_endian", "binary_big_endian"}) {
    const std::string p = (fs::path(simfilter_test::temp_dir()) / "special.ply").string();
    WriteOptions wo;
    wo.encoding = enc;
    write_cloud(p, c, wo);
    const PointCloud r = read_cloud(p);
    EXPECT_EQ(r.meta.encoding, enc);
    expect_same_cloud(c, r, enc);
    // Second generation: written from what was read (PLY extras present), still exact.
    const std::string p2 = (fs::path(simfilter_test::temp_dir()) / "special2.ply").string();
    write_cloud(p2, r);
    expect_same_cloud(c, read_cloud(p2), std::string(enc) + " second generation");
  }
}

TEST(PlyRoundTrip, CoordinatesOfEveryScalarType) {
  // x y z declared with each PLY type name (classic and sized), extreme values, ascii body.
  const std::vector<std::pair<std::string, std::string>> types = {
      {"char", "-128 127 0"},
      {"uchar", "0 255 7"},
      {"short", "-32768 32767 1"},
      {"ushort", "0 65535 2"},
      {"int", "-2147483648 2147483647 3"},
      {"uint", "0 4294967295 4"},
      {"float", "-3.4028235e+38 1e-45 -0"},
      {"double", "-1.7976931348623157e+308 5e-324 -0"},
      {"int8", "-128 127 0"},
      {"uint8", "0 255 7"},
      {"int16", "-32768 32767 1"},
      {"uint16", "0 65535 2"},
      {"int32", "-2147483648 2147483647 3"},
      {"uint32", "0 4294967295 4"},
      {"float32", "nan inf -inf"},
      {"float64", "nan 1e308 -1e-310"}};
  for (const auto& [t, vals] : types) {
    SCOPED_TRACE(t);
    const std::string dir = simfilter_test::temp_dir();
    const std::string p = (fs::path(dir) / "t.ply").string();
    std::ofstream(p) << "ply\nformat ascii 1.0\nelement vertex 1\nproperty " << t << " x\nproperty "
                     << t << " y\nproperty " << t << " z\nend_header\n"
                     << vals << "\n";
    const PointCloud a = read_cloud(p);
    ASSERT_EQ(a.size(), 1u);
    for (const char* enc : {"ascii", "binary_little_endian", "binary_big_endian"}) {
      const std::string q = (fs::path(dir) / (std::string(enc) + ".ply")).string();
      WriteOptions wo;
      wo.encoding = enc;
      write_cloud(q, a, wo);
      const PointCloud b = read_cloud(q);
      expect_same_cloud(a, b, enc);
      const auto* ex = dynamic_cast<const io::PlyExtras*>(b.meta.extras.get());
      ASSERT_NE(ex, nullptr);
      EXPECT_EQ(ex->vertex_props[0].type,
                dynamic_cast<const io::PlyExtras*>(a.meta.extras.get())->vertex_props[0].type);
    }
  }
}
