// io_util.cpp: shared helpers of the readers and writers.
#include "io/io_util.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <filesystem>
#include <limits>
#include <random>
#include <type_traits>

namespace simfilter::io {

namespace fs = std::filesystem;

FileBuffer read_file(const std::string& path) {
  FileBuffer b;
  b.path = path;
  std::error_code ec;
  if (fs::is_directory(path, ec)) fail(path, "is a folder, not a file");
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (!f) fail(path, std::string("cannot open: ") + std::strerror(errno));
  struct stat st {};
  if (fstat(fileno(f), &st) != 0) {
    std::fclose(f);
    fail(path, std::string("cannot stat: ") + std::strerror(errno));
  }
  b.bytes.resize(static_cast<std::size_t>(st.st_size));
  const std::size_t got = b.bytes.empty() ? 0 : std::fread(b.bytes.data(), 1, b.bytes.size(), f);
  const bool err = std::ferror(f) != 0;
  std::fclose(f);
  if (err || got != b.bytes.size()) fail(path, "read error");
  return b;
}

std::string at_byte(std::uint64_t offset) {
  return "byte " + std::to_string(offset);
}
std::string at_line(std::size_t line) {
  return "line " + std::to_string(line);
}

bool LineCursor::next(std::string_view& line) {
  if (p_ >= end_) return false;
  const char* nl =
      static_cast<const char*>(std::memchr(p_, '\n', static_cast<std::size_t>(end_ - p_)));
  const char* e = nl ? nl : end_;
  const char* le = e;
  if (le > p_ && le[-1] == '\r') --le;
  line = std::string_view(p_, static_cast<std::size_t>(le - p_));
  p_ = nl ? nl + 1 : end_;
  ++line_;
  return true;
}

bool Tokenizer::next(std::string_view& tok) {
  while (i_ < s_.size() && sep(s_[i_])) ++i_;
  if (i_ >= s_.size()) return false;
  const std::size_t b = i_;
  while (i_ < s_.size() && !sep(s_[i_])) ++i_;
  tok = s_.substr(b, i_ - b);
  return true;
}

std::string_view Tokenizer::rest() {
  while (i_ < s_.size() && sep(s_[i_])) ++i_;
  return s_.substr(i_);
}

std::vector<std::string_view> split_ws(std::string_view s) {
  std::vector<std::string_view> out;
  Tokenizer t(s);
  std::string_view tok;
  while (t.next(tok)) out.push_back(tok);
  return out;
}

namespace {
// from_chars does not take '+' nor the spellings some writers use for non-finite values.
template <class F>
bool parse_fp(std::string_view tok, F& v) {
  if (tok.empty()) return false;
  bool neg = false;
  std::string_view t = tok;
  if (t[0] == '+' || t[0] == '-') {
    neg = t[0] == '-';
    t.remove_prefix(1);
  }
  if (t.empty()) return false;
  if (t[0] != '.' && (t[0] < '0' || t[0] > '9')) {
    std::string low;
    for (char c : t) low += static_cast<char>(c >= 'A' && c <= 'Z' ? c + 32 : c);
    if (low == "nan" || low == "-nan" || low == "nan(ind)" || low == "1.#qnan") {
      v = neg ? -std::numeric_limits<F>::quiet_NaN() : std::numeric_limits<F>::quiet_NaN();
      return true;
    }
    if (low == "inf" || low == "infinity" || low == "1.#inf") {
      v = neg ? -std::numeric_limits<F>::infinity() : std::numeric_limits<F>::infinity();
      return true;
    }
    return false;
  }
  auto r = std::from_chars(t.data(), t.data() + t.size(), v);
  if (r.ptr != t.data() + t.size()) return false;
  if (r.ec == std::errc::result_out_of_range) {
    // Overflow to infinity or underflow to zero, as strtod does.
    errno = 0;
    const std::string s(t);
    const double d = std::strtod(s.c_str(), nullptr);
    v = static_cast<F>(d);
  } else if (r.ec != std::errc()) {
    return false;
  }
  if (neg) v = -v;
  return true;
}
}  // namespace

bool parse_double(std::string_view tok, double& v) {
  return parse_fp(tok, v);
}
bool parse_float(std::string_view tok, float& v) {
  return parse_fp(tok, v);
}

namespace {
template <class T>
bool parse_int_store(std::string_view tok, std::uint8_t* dst) {
  T v{};
  if (!parse_int(tok, v)) {
    // Some writers print integers as "3.0"; accept an integral decimal value in range.
    double d;
    if (!parse_double(tok, d) || !std::isfinite(d) || d != std::floor(d) ||
        d < static_cast<double>(std::numeric_limits<T>::lowest()) ||
        d > static_cast<double>(std::numeric_limits<T>::max()))
      return false;
    v = static_cast<T>(d);
  }
  std::memcpy(dst, &v, sizeof v);
  return true;
}
}  // namespace

bool parse_scalar(std::string_view tok, ScalarType t, std::uint8_t* dst) {
  switch (t) {
    case ScalarType::Int8:
      return parse_int_store<std::int8_t>(tok, dst);
    case ScalarType::UInt8:
      return parse_int_store<std::uint8_t>(tok, dst);
    case ScalarType::Int16:
      return parse_int_store<std::int16_t>(tok, dst);
    case ScalarType::UInt16:
      return parse_int_store<std::uint16_t>(tok, dst);
    case ScalarType::Int32:
      return parse_int_store<std::int32_t>(tok, dst);
    case ScalarType::UInt32:
      return parse_int_store<std::uint32_t>(tok, dst);
    case ScalarType::Int64:
      return parse_int_store<std::int64_t>(tok, dst);
    case ScalarType::UInt64:
      return parse_int_store<std::uint64_t>(tok, dst);
    case ScalarType::Float32: {
      float v;
      if (!parse_float(tok, v)) return false;
      std::memcpy(dst, &v, 4);
      return true;
    }
    case ScalarType::Float64: {
      double v;
      if (!parse_double(tok, v)) return false;
      std::memcpy(dst, &v, 8);
      return true;
    }
  }
  return false;
}

void append_double(std::string& out, double v) {
  if (std::isnan(v)) {
    out += std::signbit(v) ? "-nan" : "nan";
    return;
  }
  char buf[64];
  auto r = std::to_chars(buf, buf + sizeof buf, v);
  out.append(buf, r.ptr);
}

void append_float(std::string& out, float v) {
  if (std::isnan(v)) {
    out += std::signbit(v) ? "-nan" : "nan";
    return;
  }
  char buf[64];
  auto r = std::to_chars(buf, buf + sizeof buf, v);
  out.append(buf, r.ptr);
}

namespace {
template <class T>
T ld(const std::uint8_t* p) {
  T v;
  std::memcpy(&v, p, sizeof v);
  return v;
}
}  // namespace

void append_scalar(std::string& out, ScalarType t, const std::uint8_t* p) {
  switch (t) {
    case ScalarType::Int8:
      append_int(out, static_cast<int>(ld<std::int8_t>(p)));
      break;
    case ScalarType::UInt8:
      append_int(out, static_cast<unsigned>(ld<std::uint8_t>(p)));
      break;
    case ScalarType::Int16:
      append_int(out, ld<std::int16_t>(p));
      break;
    case ScalarType::UInt16:
      append_int(out, ld<std::uint16_t>(p));
      break;
    case ScalarType::Int32:
      append_int(out, ld<std::int32_t>(p));
      break;
    case ScalarType::UInt32:
      append_int(out, ld<std::uint32_t>(p));
      break;
    case ScalarType::Int64:
      append_int(out, ld<std::int64_t>(p));
      break;
    case ScalarType::UInt64:
      append_int(out, ld<std::uint64_t>(p));
      break;
    case ScalarType::Float32:
      append_float(out, ld<float>(p));
      break;
    case ScalarType::Float64:
      append_double(out, ld<double>(p));
      break;
  }
}

bool is_float_type(ScalarType t) {
  return t == ScalarType::Float32 || t == ScalarType::Float64;
}

void byteswap_inplace(std::uint8_t* p, std::size_t n, std::size_t size) {
  if (size <= 1) return;
  for (std::size_t i = 0; i < n; ++i, p += size)
    for (std::size_t a = 0, b = size - 1; a < b; ++a, --b) std::swap(p[a], p[b]);
}

bool host_is_little_endian() {
  const std::uint16_t one = 1;
  std::uint8_t b;
  std::memcpy(&b, &one, 1);
  return b == 1;
}

Attribute float64_attribute(std::string name, const std::vector<double>& values) {
  Attribute a;
  a.name = std::move(name);
  a.type = ScalarType::Float64;
  a.bytes.resize(values.size() * 8);
  if (!values.empty())  // an empty cloud's vectors have no storage: memcpy(null) is undefined
    std::memcpy(a.bytes.data(), values.data(), a.bytes.size());
  return a;
}

void set_positions(PointCloud& c, std::vector<double>&& xs, std::vector<double>&& ys,
                   std::vector<double>&& zs) {
  const std::size_t n = xs.size();
  double lo[3] = {INFINITY, INFINITY, INFINITY}, hi[3] = {-INFINITY, -INFINITY, -INFINITY};
  for (std::size_t i = 0; i < n; ++i) {
    if (!(std::isfinite(xs[i]) && std::isfinite(ys[i]) && std::isfinite(zs[i]))) continue;
    lo[0] = std::min(lo[0], xs[i]);
    hi[0] = std::max(hi[0], xs[i]);
    lo[1] = std::min(lo[1], ys[i]);
    hi[1] = std::max(hi[1], ys[i]);
    lo[2] = std::min(lo[2], zs[i]);
    hi[2] = std::max(hi[2], zs[i]);
  }
  for (int a = 0; a < 3; ++a) c.origin[a] = lo[a] <= hi[a] ? 0.5 * (lo[a] + hi[a]) : 0.0;
  c.x.resize(n);
  c.y.resize(n);
  c.z.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    c.x[i] = static_cast<float>(xs[i] - c.origin[0]);
    c.y[i] = static_cast<float>(ys[i] - c.origin[1]);
    c.z[i] = static_cast<float>(zs[i] - c.origin[2]);
  }
  auto src = std::make_shared<SourceCoords>();
  src->x = std::move(xs);
  src->y = std::move(ys);
  src->z = std::move(zs);
  c.source = std::move(src);
}

namespace {
inline bool same_float(float a, float b) {
  if (std::isnan(a) && std::isnan(b)) return true;
  std::uint32_t ua, ub;
  std::memcpy(&ua, &a, 4);
  std::memcpy(&ub, &b, 4);
  return ua == ub;
}
}  // namespace

double output_coord(const PointCloud& c, std::size_t i, int axis) {
  const std::vector<float>& p = axis == 0 ? c.x : (axis == 1 ? c.y : c.z);
  if (c.source) {
    const std::vector<double>& s =
        axis == 0 ? c.source->x : (axis == 1 ? c.source->y : c.source->z);
    if (i < s.size() && same_float(static_cast<float>(s[i] - c.origin[axis]), p[i])) return s[i];
  }
  return c.origin[axis] + static_cast<double>(p[i]);
}

bool positions_unchanged(const PointCloud& c) {
  if (!c.source || c.source->x.size() != c.size() || c.source->y.size() != c.size() ||
      c.source->z.size() != c.size())
    return false;
  for (std::size_t i = 0; i < c.size(); ++i)
    if (!same_float(static_cast<float>(c.source->x[i] - c.origin[0]), c.x[i]) ||
        !same_float(static_cast<float>(c.source->y[i] - c.origin[1]), c.y[i]) ||
        !same_float(static_cast<float>(c.source->z[i] - c.origin[2]), c.z[i]))
      return false;
  return true;
}

void output_coords(const PointCloud& c, std::vector<double>& xs, std::vector<double>& ys,
                   std::vector<double>& zs) {
  const std::size_t n = c.size();
  xs.resize(n);
  ys.resize(n);
  zs.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    xs[i] = output_coord(c, i, 0);
    ys[i] = output_coord(c, i, 1);
    zs[i] = output_coord(c, i, 2);
  }
}

bool all_float_exact(const std::vector<double>& v) {
  for (double d : v)
    if (!std::isnan(d) && static_cast<double>(static_cast<float>(d)) != d) return false;
  return true;
}

AtomicFile::AtomicFile(const std::string& path) : path_(path) {
  fs::path p(path);
  fs::path dir = p.parent_path();
  if (dir.empty()) dir = ".";
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) fail(path, "output folder does not exist");
  std::string tmpl = (dir / ("." + p.filename().string() + ".tmpXXXXXX")).string();
  std::vector<char> buf(tmpl.begin(), tmpl.end());
  buf.push_back('\0');
  const int fd = mkstemp(buf.data());
  if (fd < 0) fail(path, std::string("cannot create a temporary file: ") + std::strerror(errno));
  tmp_ = buf.data();
  f_ = fdopen(fd, "wb");
  if (!f_) {
    ::close(fd);
    ::unlink(tmp_.c_str());
    fail(path, "cannot open temporary file");
  }
  std::setvbuf(f_, nullptr, _IOFBF, 1 << 20);
}

AtomicFile::~AtomicFile() {
  if (f_) std::fclose(f_);
  if (!done_ && !tmp_.empty()) ::unlink(tmp_.c_str());
}

void AtomicFile::write(const void* data, std::size_t n) {
  if (n == 0) return;
  if (std::fwrite(data, 1, n, f_) != n)
    fail(path_, std::string("write error: ") + std::strerror(errno));
}

void AtomicFile::commit() {
  const bool bad = std::fflush(f_) != 0 || std::ferror(f_) != 0;
  ::fchmod(fileno(f_), 0644);  // mkstemp makes it 0600
  const int rc = std::fclose(f_);
  f_ = nullptr;
  if (bad || rc != 0) fail(path_, std::string("write error: ") + std::strerror(errno));
  if (std::rename(tmp_.c_str(), path_.c_str()) != 0)
    fail(path_,
         std::string("cannot rename the temporary file into place: ") + std::strerror(errno));
  done_ = true;
}

}  // namespace simfilter::io
