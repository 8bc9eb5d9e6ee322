// simfilter/cloud.hpp: the in-memory point cloud, structure of arrays, nothing lost from the file.
#pragma once
#include <array>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

namespace simfilter {

/// Scalar types a per-point property can have in a file.
enum class ScalarType : std::uint8_t {
  Int8,
  UInt8,
  Int16,
  UInt16,
  Int32,
  UInt32,
  Int64,
  UInt64,
  Float32,
  Float64
};

std::size_t scalar_size(ScalarType t);
/// Canonical name: "int8", "uint8", ..., "float32", "float64".
const char* scalar_name(ScalarType t);

/// One per-point property column (colour, intensity, normal component, label...), kept in
/// its original type and name. Values are stored in native byte order.
struct Attribute {
  std::string name;
  ScalarType type = ScalarType::Float32;
  std::vector<std::uint8_t> bytes;  ///< size() == count() * scalar_size(type)

  std::size_t count() const { return bytes.size() / scalar_size(type); }
  /// Value of point i converted to double (exact for every type but 64-bit integers > 2^53).
  double get(std::size_t i) const;
  /// Store v at point i, converted to the column's type.
  void set(std::size_t i, double v);
  template <class T>
  T* data() {
    return reinterpret_cast<T*>(bytes.data());
  }
  template <class T>
  const T* data() const {
    return reinterpret_cast<const T*>(bytes.data());
  }
};

/// File formats simfilter reads and writes.
enum class Format { Unknown, Ply, Xyz, Pcd, Las, Off, Obj };

/// Format-specific content that is not per-point data (PLY elements other than the vertex,
/// LAS header and VLRs, PCD header fields, OFF faces...). Owned by the reader that made it;
/// writers of the same format use it to write everything back.
struct FormatExtras {
  virtual ~FormatExtras() = default;
  virtual Format format() const = 0;
};

/// What the file held besides the points themselves.
struct FileMeta {
  Format format = Format::Unknown;
  std::string encoding;               ///< e.g. "ascii", "binary_little_endian", "binary_compressed"
  std::vector<std::string> comments;  ///< header comments, in order
  std::shared_ptr<const FormatExtras> extras;
};

/// The exact coordinates the file held, kept so that points whose position was not changed
/// are written back bit for bit (double PLY values, LAS integers).
struct SourceCoords {
  std::vector<double> x, y, z;
};

/// A point cloud as structure of arrays. Positions are float32 relative to a double-precision
/// origin (the bounding-box centre of the finite points), so georeferenced coordinates near
/// 1e6 keep sub-millimetre precision. A point with a NaN or infinite coordinate is invalid:
/// it is kept, never used as a neighbour, and written back unchanged.
struct PointCloud {
  std::array<double, 3> origin{0.0, 0.0, 0.0};
  std::vector<float> x, y, z;            ///< position - origin
  std::vector<Attribute> attributes;     ///< every other per-point property, in file order
  std::shared_ptr<SourceCoords> source;  ///< may be null (e.g. a cloud built in memory)
  FileMeta meta;

  std::size_t size() const { return x.size(); }
  bool valid(std::size_t i) const;  ///< all three coordinates finite
  std::size_t count_invalid() const;
  /// Absolute coordinate of point i, axis 0..2.
  double absolute(std::size_t i, int axis) const;
  Attribute* find(const std::string& name);
  const Attribute* find(const std::string& name) const;
  /// Store a: replaces the attribute of the same name in place, or appends it.
  Attribute& put(Attribute a);
  /// Resize the position arrays and every attribute to n points (new entries zero).
  void resize(std::size_t n);
  /// Recompute origin as the centre of the finite points' bounding box and re-express x, y, z.
  void recentre();
};

/// Make a cloud from absolute coordinates (origin set to the bounding-box centre).
PointCloud make_cloud(const std::vector<double>& x, const std::vector<double>& y,
                      const std::vector<double>& z);

}  // namespace simfilter
