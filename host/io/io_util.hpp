// io_util.hpp: shared helpers of the readers and writers (whole-file buffers, text cursors,
// number parsing and printing, byte order, positions with exact source coordinates, atomic output).
#pragma once
#include <charconv>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <simfilter/cloud.hpp>
#include <simfilter/error.hpp>
#include <string>
#include <string_view>
#include <vector>

#include "common/scalar.hpp"

namespace simfilter::io {

/// A whole input file in memory (inputs are read once, then parsed in place).
struct FileBuffer {
  std::string path;
  std::vector<std::uint8_t> bytes;
  std::size_t size() const { return bytes.size(); }
  const char* chars() const { return reinterpret_cast<const char*>(bytes.data()); }
};

FileBuffer read_file(const std::string& path);

/// "byte N" / "line N" fragments for error messages.
std::string at_byte(std::uint64_t offset);
std::string at_line(std::size_t line);

/// Line-by-line cursor over a text region; line numbers are 1-based and count from the start
/// of the file. Lines end at '\n'; a trailing '\r' is removed.
class LineCursor {
 public:
  LineCursor(const char* begin, const char* end, std::size_t first_line = 1)
      : p_(begin), begin_(begin), end_(end), line_(first_line - 1) {}
  /// Next line (without its terminator); false at the end of the region.
  bool next(std::string_view& line);
  std::size_t line() const { return line_; }  ///< number of the line last returned
  const char* pos() const { return p_; }      ///< start of the next line
  bool at_end() const { return p_ >= end_; }
  std::size_t consumed() const { return static_cast<std::size_t>(p_ - begin_); }

 private:
  const char* p_;
  const char* begin_;
  const char* end_;
  std::size_t line_;
};

/// Splits a line into tokens separated by spaces, tabs (and commas when `comma` is set).
class Tokenizer {
 public:
  explicit Tokenizer(std::string_view s, bool comma = false) : s_(s), comma_(comma) {}
  bool next(std::string_view& tok);
  /// Everything after the current position, leading separators removed.
  std::string_view rest();

 private:
  bool sep(char c) const { return c == ' ' || c == '\t' || c == '\r' || (comma_ && c == ','); }
  std::string_view s_;
  std::size_t i_ = 0;
  bool comma_;
};

std::vector<std::string_view> split_ws(std::string_view s);

/// Parse a whole token as a number; accepts a leading '+', "nan", "inf", "infinity".
bool parse_double(std::string_view tok, double& v);
bool parse_float(std::string_view tok, float& v);
template <class T>
bool parse_int(std::string_view tok, T& v) {
  if (!tok.empty() && tok[0] == '+') tok.remove_prefix(1);
  if (tok.empty()) return false;
  auto r = std::from_chars(tok.data(), tok.data() + tok.size(), v);
  return r.ec == std::errc() && r.ptr == tok.data() + tok.size();
}
/// Parse a token into one value of type t, stored in native byte order at dst.
bool parse_scalar(std::string_view tok, ScalarType t, std::uint8_t* dst);
/// Append the value at src (type t, native order) as the shortest text that reads back exactly.
void append_scalar(std::string& out, ScalarType t, const std::uint8_t* src);
void append_double(std::string& out, double v);
void append_float(std::string& out, float v);
template <class T>
void append_int(std::string& out, T v) {
  char buf[32];
  auto r = std::to_chars(buf, buf + sizeof buf, v);
  out.append(buf, r.ptr);
}

/// Reverse the bytes of each of n values of `size` bytes.
void byteswap_inplace(std::uint8_t* p, std::size_t n, std::size_t size);
bool host_is_little_endian();
template <class T>
T load_le(const std::uint8_t* p) {
  T v;
  std::memcpy(&v, p, sizeof(T));
  if (!host_is_little_endian()) byteswap_inplace(reinterpret_cast<std::uint8_t*>(&v), 1, sizeof(T));
  return v;
}
template <class T>
void store_le(std::uint8_t* p, T v) {
  if (!host_is_little_endian()) byteswap_inplace(reinterpret_cast<std::uint8_t*>(&v), 1, sizeof(T));
  std::memcpy(p, &v, sizeof(T));
}

// store_scalar / scalar_to_double: common/scalar.hpp (shared with Attribute).
using simfilter::scalar_to_double;
using simfilter::store_scalar;
bool is_float_type(ScalarType t);

/// A float64 attribute holding the values of a text column (XYZ, OFF, OBJ readers).
Attribute float64_attribute(std::string name, const std::vector<double>& values);

/// Set the cloud's positions from absolute coordinates: origin = centre of the finite points'
/// bounding box, x/y/z = float(coordinate - origin), source = the exact coordinates.
void set_positions(PointCloud& c, std::vector<double>&& xs, std::vector<double>&& ys,
                   std::vector<double>&& zs);

/// Coordinate of point i to write: the exact source value when the float position is
/// unchanged (bitwise, NaN equal to NaN), else origin + float position.
double output_coord(const PointCloud& c, std::size_t i, int axis);
/// True when every point still has its source coordinates (nothing moved, nothing added).
bool positions_unchanged(const PointCloud& c);
/// All three axes of every point, as output_coord gives them.
void output_coords(const PointCloud& c, std::vector<double>& xs, std::vector<double>& ys,
                   std::vector<double>& zs);
/// True when every value is exactly a float32 (NaN and inf included).
bool all_float_exact(const std::vector<double>& v);

/// A file written to a temporary name in the target folder, renamed into place by commit().
/// Destroyed without commit(), it removes the temporary file.
class AtomicFile {
 public:
  explicit AtomicFile(const std::string& path);
  ~AtomicFile();
  AtomicFile(const AtomicFile&) = delete;
  AtomicFile& operator=(const AtomicFile&) = delete;
  void write(const void* data, std::size_t n);
  void write(std::string_view s) { write(s.data(), s.size()); }
  /// Write and clear a staging buffer once it grows large.
  void flush_if_large(std::string& buf) {
    if (buf.size() >= (1u << 20)) {
      write(buf);
      buf.clear();
    }
  }
  void commit();

 private:
  std::string path_, tmp_;
  std::FILE* f_ = nullptr;
  bool done_ = false;
};

[[noreturn]] inline void fail(const std::string& file, const std::string& msg) {
  throw IoError(file, msg);
}

}  // namespace simfilter::io
