// ply.cpp: PLY reader and writer (ascii, binary little and big endian), every scalar type, list
// properties, extra elements, comment and obj_info lines.
#include <algorithm>
#include <cmath>
#include <limits>

#include "io/formats.hpp"

namespace simfilter::io {

namespace {

bool ply_type(std::string_view s, ScalarType& t) {
  static const struct {
    const char* name;
    ScalarType type;
  } kTypes[] = {{"char", ScalarType::Int8},      {"int8", ScalarType::Int8},
                {"uchar", ScalarType::UInt8},    {"uint8", ScalarType::UInt8},
                {"short", ScalarType::Int16},    {"int16", ScalarType::Int16},
                {"ushort", ScalarType::UInt16},  {"uint16", ScalarType::UInt16},
                {"int", ScalarType::Int32},      {"int32", ScalarType::Int32},
                {"uint", ScalarType::UInt32},    {"uint32", ScalarType::UInt32},
                {"int64", ScalarType::Int64},    {"uint64", ScalarType::UInt64},
                {"float", ScalarType::Float32},  {"float32", ScalarType::Float32},
                {"double", ScalarType::Float64}, {"float64", ScalarType::Float64}};
  for (const auto& k : kTypes)
    if (s == k.name) {
      t = k.type;
      return true;
    }
  return false;
}

/// PLY spelling written back: the classic names, which every reader knows.
const char* ply_type_name(ScalarType t) {
  switch (t) {
    case ScalarType::Int8:
      return "char";
    case ScalarType::UInt8:
      return "uchar";
    case ScalarType::Int16:
      return "short";
    case ScalarType::UInt16:
      return "ushort";
    case ScalarType::Int32:
      return "int";
    case ScalarType::UInt32:
      return "uint";
    case ScalarType::Int64:
      return "int64";
    case ScalarType::UInt64:
      return "uint64";
    case ScalarType::Float32:
      return "float";
    case ScalarType::Float64:
      return "double";
  }
  return "?";
}

enum class Enc { Ascii, BinLE, BinBE };

/// List length stored at p (native order), or -1 if negative / not an integer.
std::int64_t list_len(ScalarType t, const std::uint8_t* p) {
  const double d = scalar_to_double(t, p);
  if (!(d >= 0) || d != std::floor(d)) return -1;
  return static_cast<std::int64_t>(d);
}

/// Whitespace token stream over the ascii body, keeping line numbers.
class TokenStream {
 public:
  TokenStream(const char* b, const char* e, std::size_t line) : p_(b), e_(e), line_(line) {}
  bool next(std::string_view& tok) {
    while (p_ < e_ && (*p_ == ' ' || *p_ == '\t' || *p_ == '\r' || *p_ == '\n')) {
      if (*p_ == '\n') ++line_;
      ++p_;
    }
    if (p_ >= e_) return false;
    const char* b = p_;
    while (p_ < e_ && !(*p_ == ' ' || *p_ == '\t' || *p_ == '\r' || *p_ == '\n')) ++p_;
    tok = std::string_view(b, static_cast<std::size_t>(p_ - b));
    return true;
  }
  std::size_t line() const { return line_; }

 private:
  const char* p_;
  const char* e_;
  std::size_t line_;
};

struct Header {
  Enc enc = Enc::Ascii;
  std::string encoding;
  std::vector<PlyElement> elements;
  std::vector<std::string> lines;
  std::vector<std::string> comments;
  std::size_t data_offset = 0;
  std::size_t data_line = 0;  ///< line number of the first body line (ascii)
};

Header parse_header(const FileBuffer& f) {
  Header h;
  const char* b = f.chars();
  LineCursor lc(b, b + f.size());
  std::string_view line;
  if (!lc.next(line) || line != "ply")
    fail(f.path, at_byte(0) + ": not a PLY file (the first line must be 'ply')");
  bool have_format = false, ended = false;
  while (lc.next(line)) {
    const std::string where = at_line(lc.line()) + ": ";
    Tokenizer tk(line);
    std::string_view kw;
    if (!tk.next(kw)) continue;  // blank line
    if (kw == "end_header") {
      ended = true;
      break;
    }
    if (kw == "comment" || kw == "obj_info") {
      std::string_view rest = line.substr(std::min(line.size(), kw.size() + 1));
      h.lines.emplace_back(line);
      if (kw == "comment") h.comments.emplace_back(rest);
      continue;
    }
    auto toks = split_ws(line);
    if (kw == "format") {
      if (toks.size() != 3) fail(f.path, where + "expected 'format <encoding> 1.0'");
      if (toks[1] == "ascii")
        h.enc = Enc::Ascii;
      else if (toks[1] == "binary_little_endian")
        h.enc = Enc::BinLE;
      else if (toks[1] == "binary_big_endian")
        h.enc = Enc::BinBE;
      else
        fail(f.path, where + "unknown PLY encoding '" + std::string(toks[1]) + "'");
      if (toks[2] != "1.0")
        fail(f.path, where + "unsupported PLY version '" + std::string(toks[2]) + "'");
      h.encoding = std::string(toks[1]);
      have_format = true;
    } else if (kw == "element") {
      if (toks.size() != 3) fail(f.path, where + "expected 'element <name> <count>'");
      PlyElement e;
      e.name = std::string(toks[1]);
      if (!parse_int(toks[2], e.count))
        fail(f.path,
             where + "element count '" + std::string(toks[2]) + "' is not a non-negative integer");
      for (const auto& o : h.elements)
        if (o.name == e.name) fail(f.path, where + "element '" + e.name + "' declared twice");
      h.elements.push_back(std::move(e));
    } else if (kw == "property") {
      if (h.elements.empty()) fail(f.path, where + "property before any element");
      PlyProperty p;
      if (toks.size() >= 2 && toks[1] == "list") {
        if (toks.size() != 5)
          fail(f.path, where + "expected 'property list <count type> <item type> <name>'");
        if (!ply_type(toks[2], p.count_type))
          fail(f.path, where + "unknown type '" + std::string(toks[2]) + "'");
        if (is_float_type(p.count_type))
          fail(f.path, where + "list count type must be an integer type, not '" +
                           std::string(toks[2]) + "'");
        if (!ply_type(toks[3], p.type))
          fail(f.path, where + "unknown type '" + std::string(toks[3]) + "'");
        p.is_list = true;
        p.name = std::string(toks[4]);
      } else {
        if (toks.size() != 3) fail(f.path, where + "expected 'property <type> <name>'");
        if (!ply_type(toks[1], p.type))
          fail(f.path, where + "unknown type '" + std::string(toks[1]) + "'");
        p.name = std::string(toks[2]);
      }
      PlyElement& e = h.elements.back();
      for (const auto& o : e.props)
        if (o.name == p.name)
          fail(f.path, where + "property '" + p.name + "' named twice in element '" + e.name + "'");
      e.props.push_back(std::move(p));
    } else {
      fail(f.path, where + "unexpected header line '" + std::string(line.substr(0, 60)) + "'");
    }
  }
  if (!ended) fail(f.path, "missing end_header (the header never ends)");
  if (!have_format) fail(f.path, "missing 'format' line in the header");
  h.data_offset = lc.consumed();
  h.data_line = lc.line() + 1;
  return h;
}

/// Reads one element's records generically into packed native storage (binary body).
std::size_t read_binary_element(const FileBuffer& f, std::size_t off, bool swap, PlyElement& e) {
  const std::uint8_t* base = f.bytes.data();
  const std::size_t end = f.size();
  bool fixed = true;
  std::size_t rec = 0;
  for (const auto& p : e.props) {
    if (p.is_list) fixed = false;
    rec += p.is_list ? scalar_size(p.count_type) : scalar_size(p.type);
  }
  if (fixed) {
    const std::size_t bytes = static_cast<std::size_t>(e.count) * rec;
    if (bytes > end - off)
      fail(f.path, at_byte(end) + ": file ends inside element '" + e.name + "' (needs " +
                       std::to_string(bytes) + " bytes from " + at_byte(off) + ")");
    e.data.assign(base + off, base + off + bytes);
    if (swap) {
      std::uint8_t* d = e.data.data();
      for (std::uint64_t r = 0; r < e.count; ++r)
        for (const auto& p : e.props) {
          byteswap_inplace(d, 1, scalar_size(p.type));
          d += scalar_size(p.type);
        }
    }
    return off + bytes;
  }
  e.data.reserve(static_cast<std::size_t>(e.count) * rec);  // count checked against the size
  for (std::uint64_t r = 0; r < e.count; ++r) {
    for (const auto& p : e.props) {
      const std::size_t cs = scalar_size(p.is_list ? p.count_type : p.type);
      if (cs > end - off)
        fail(f.path, at_byte(off) + ": file ends inside element '" + e.name + "' record " +
                         std::to_string(r));
      std::uint8_t tmp[8];
      std::memcpy(tmp, base + off, cs);
      if (swap) byteswap_inplace(tmp, 1, cs);
      e.data.insert(e.data.end(), tmp, tmp + cs);
      off += cs;
      if (!p.is_list) continue;
      const std::int64_t n = list_len(p.count_type, tmp);
      if (n < 0)
        fail(f.path, at_byte(off - cs) + ": negative list length in element '" + e.name +
                         "' record " + std::to_string(r));
      const std::size_t is = scalar_size(p.type);
      if (static_cast<std::uint64_t>(n) > (end - off) / is)
        fail(f.path, at_byte(off) + ": file ends inside a list of element '" + e.name +
                         "' record " + std::to_string(r));
      const std::size_t at = e.data.size();
      e.data.insert(e.data.end(), base + off, base + off + n * is);
      if (swap) byteswap_inplace(e.data.data() + at, static_cast<std::size_t>(n), is);
      off += static_cast<std::size_t>(n) * is;
    }
  }
  return off;
}

void read_ascii_element(const FileBuffer& f, TokenStream& ts, PlyElement& e) {
  std::size_t rec = 0;
  for (const auto& p : e.props) rec += p.is_list ? scalar_size(p.count_type) : scalar_size(p.type);
  e.data.reserve(static_cast<std::size_t>(e.count) * rec);
  std::string_view tok;
  std::uint8_t tmp[8];
  for (std::uint64_t r = 0; r < e.count; ++r) {
    for (const auto& p : e.props) {
      if (!ts.next(tok))
        fail(f.path, at_line(ts.line()) + ": file ends inside element '" + e.name + "' (record " +
                         std::to_string(r) + " of " + std::to_string(e.count) + ")");
      const ScalarType t0 = p.is_list ? p.count_type : p.type;
      if (!parse_scalar(tok, t0, tmp))
        fail(f.path, at_line(ts.line()) + ": expected a " + ply_type_name(t0) + " for property '" +
                         p.name + "' of element '" + e.name + "', found '" +
                         std::string(tok.substr(0, 40)) + "'");
      e.data.insert(e.data.end(), tmp, tmp + scalar_size(t0));
      if (!p.is_list) continue;
      const std::int64_t n = list_len(p.count_type, tmp);
      if (n < 0)
        fail(f.path, at_line(ts.line()) + ": negative list length in element '" + e.name + "'");
      for (std::int64_t k = 0; k < n; ++k) {
        if (!ts.next(tok))
          fail(f.path,
               at_line(ts.line()) + ": file ends inside a list of element '" + e.name + "'");
        if (!parse_scalar(tok, p.type, tmp))
          fail(f.path, at_line(ts.line()) + ": expected a " + ply_type_name(p.type) + " in list '" +
                           p.name + "' of element '" + e.name + "', found '" +
                           std::string(tok.substr(0, 40)) + "'");
        e.data.insert(e.data.end(), tmp, tmp + scalar_size(p.type));
      }
    }
  }
}

/// Checks every element count against the bytes left, before anything is allocated.
void check_counts(const FileBuffer& f, const Header& h) {
  const std::size_t left = f.size() - h.data_offset;
  long double need = 0;
  for (const auto& e : h.elements) {
    std::size_t rec = 0;
    for (const auto& p : e.props) {
      if (h.enc == Enc::Ascii)
        rec += 2;  // a digit and a separator at least
      else
        rec += p.is_list ? scalar_size(p.count_type) : scalar_size(p.type);
    }
    need += static_cast<long double>(e.count) * rec;
  }
  // The last separator of an ascii body may be missing.
  if (need > static_cast<long double>(left) + (h.enc == Enc::Ascii ? 1 : 0))
    fail(f.path, at_byte(h.data_offset) + ": the header's element counts need at least " +
                     std::to_string(static_cast<unsigned long long>(need)) +
                     " bytes of data but only " + std::to_string(left) +
                     " follow the header (truncated file or wrong count)");
}

}  // namespace

PointCloud read_ply(const FileBuffer& f) {
  Header h = parse_header(f);
  check_counts(f, h);
  auto ex = std::make_shared<PlyExtras>();
  ex->header_lines = h.lines;
  std::size_t vi = h.elements.size();
  for (std::size_t i = 0; i < h.elements.size(); ++i)
    if (h.elements[i].name == "vertex") vi = i;
  if (vi == h.elements.size()) fail(f.path, "no 'vertex' element in the header");
  PlyElement& ve = h.elements[vi];
  int axis_prop[3] = {-1, -1, -1};
  for (std::size_t k = 0; k < ve.props.size(); ++k) {
    const auto& p = ve.props[k];
    const int a = p.name == "x" ? 0 : (p.name == "y" ? 1 : (p.name == "z" ? 2 : -1));
    if (p.is_list)
      fail(f.path, "list property '" + p.name + "' in element 'vertex' is not supported");
    if (a >= 0) axis_prop[a] = static_cast<int>(k);
  }
  for (int a = 0; a < 3; ++a)
    if (axis_prop[a] < 0)
      fail(f.path, std::string("element 'vertex' has no property '") + "xyz"[a] + "'");

  PointCloud c;
  const std::size_t n = static_cast<std::size_t>(ve.count);
  std::vector<double> pos[3];
  for (auto& v : pos) v.resize(n);
  // Column sinks for the vertex properties: an axis or an attribute.
  std::vector<std::uint8_t*> dst(ve.props.size(), nullptr);
  std::vector<int> axis_of(ve.props.size(), -1);
  for (std::size_t k = 0; k < ve.props.size(); ++k) {
    for (int a = 0; a < 3; ++a)
      if (axis_prop[a] == static_cast<int>(k)) axis_of[k] = a;
    if (axis_of[k] >= 0) continue;
    Attribute at;
    at.name = ve.props[k].name;
    at.type = ve.props[k].type;
    at.bytes.resize(n * scalar_size(at.type));
    c.attributes.push_back(std::move(at));
  }
  {
    std::size_t ai = 0;
    for (std::size_t k = 0; k < ve.props.size(); ++k)
      if (axis_of[k] < 0) dst[k] = c.attributes[ai++].bytes.data();
  }

  const bool swap = (h.enc == Enc::BinLE) != host_is_little_endian() && h.enc != Enc::Ascii;
  if (h.enc == Enc::Ascii) {
    const char* b = f.chars();
    TokenStream ts(b + h.data_offset, b + f.size(), h.data_line);
    for (std::size_t ei = 0; ei < h.elements.size(); ++ei) {
      PlyElement& e = h.elements[ei];
      if (ei != vi) {
        read_ascii_element(f, ts, e);
        continue;
      }
      std::string_view tok;
      std::uint8_t tmp[8];
      for (std::size_t i = 0; i < n; ++i)
        for (std::size_t k = 0; k < e.props.size(); ++k) {
          const PlyProperty& p = e.props[k];
          if (!ts.next(tok))
            fail(f.path, at_line(ts.line()) + ": file ends inside element 'vertex' (vertex " +
                             std::to_string(i) + " of " + std::to_string(n) + ")");
          const std::size_t s = scalar_size(p.type);
          std::uint8_t* d = axis_of[k] >= 0 ? tmp : dst[k] + i * s;
          if (!parse_scalar(tok, p.type, d))
            fail(f.path, at_line(ts.line()) + ": expected a " + ply_type_name(p.type) +
                             " for property '" + p.name + "' of vertex " + std::to_string(i) +
                             ", found '" + std::string(tok.substr(0, 40)) + "'");
          if (axis_of[k] >= 0) pos[axis_of[k]][i] = scalar_to_double(p.type, tmp);
        }
    }
  } else {
    std::size_t off = h.data_offset;
    for (std::size_t ei = 0; ei < h.elements.size(); ++ei) {
      PlyElement& e = h.elements[ei];
      if (ei != vi) {
        off = read_binary_element(f, off, swap, e);
        continue;
      }
      std::size_t rec = 0;
      std::vector<std::size_t> at(e.props.size());
      for (std::size_t k = 0; k < e.props.size(); ++k) {
        at[k] = rec;
        rec += scalar_size(e.props[k].type);
      }
      if (n * rec > f.size() - off)
        fail(f.path, at_byte(f.size()) + ": file ends inside element 'vertex' (" +
                         std::to_string(n) + " vertices of " + std::to_string(rec) +
                         " bytes need " + std::to_string(n * rec) + " bytes from " + at_byte(off) +
                         ")");
      const std::uint8_t* src = f.bytes.data() + off;
      for (std::size_t k = 0; k < e.props.size(); ++k) {
        const ScalarType t = e.props[k].type;
        const std::size_t s = scalar_size(t);
        if (axis_of[k] >= 0) {
          double* out = pos[axis_of[k]].data();
          std::uint8_t tmp[8];
          for (std::size_t i = 0; i < n; ++i) {
            std::memcpy(tmp, src + i * rec + at[k], s);
            if (swap) byteswap_inplace(tmp, 1, s);
            out[i] = scalar_to_double(t, tmp);
          }
        } else {
          std::uint8_t* d = dst[k];
          if (rec == s) {
            std::memcpy(d, src, n * s);
          } else {
            for (std::size_t i = 0; i < n; ++i) std::memcpy(d + i * s, src + i * rec + at[k], s);
          }
          if (swap) byteswap_inplace(d, n, s);
        }
      }
      off += n * rec;
    }
  }

  set_positions(c, std::move(pos[0]), std::move(pos[1]), std::move(pos[2]));
  ex->vertex_props = ve.props;
  ve.props.clear();  // the vertex entry is a placeholder; its values live in the cloud
  ex->vertex_index = vi;
  ex->elements = std::move(h.elements);
  c.meta.format = Format::Ply;
  c.meta.encoding = h.encoding;
  c.meta.comments = std::move(h.comments);
  c.meta.extras = ex;
  return c;
}

namespace {

struct VertexColumn {
  std::string name;
  ScalarType type;
  int axis = -1;                    ///< 0..2 for a coordinate
  const Attribute* attr = nullptr;  ///< else the attribute
};

std::string clean_name(const std::string& s) {
  std::string o = s.empty() ? std::string("unnamed") : s;
  for (char& ch : o)
    if (ch == ' ' || ch == '\t' || ch == '\n' || ch == '\r') ch = '_';
  return o;
}

/// Store value v (double) as type t at p, native order.
void store_as(ScalarType t, double v, std::uint8_t* p) {
  store_scalar(t, v, p);
}

/// Writes element records from packed native storage.
void write_element(AtomicFile& out, const PlyElement& e, Enc enc) {
  const bool native_le = host_is_little_endian();
  bool fixed = true;
  for (const auto& p : e.props) fixed = fixed && !p.is_list;
  if (enc != Enc::Ascii && ((enc == Enc::BinLE) == native_le)) {
    out.write(e.data.data(), e.data.size());
    return;
  }
  std::string buf;
  const std::uint8_t* d = e.data.data();
  std::uint8_t tmp[8];
  for (std::uint64_t r = 0; r < e.count; ++r) {
    for (std::size_t k = 0; k < e.props.size(); ++k) {
      const PlyProperty& p = e.props[k];
      const ScalarType t0 = p.is_list ? p.count_type : p.type;
      const std::size_t s0 = scalar_size(t0);
      std::int64_t n = 0;
      if (p.is_list) n = list_len(t0, d);
      if (enc == Enc::Ascii) {
        if (k) buf += ' ';
        append_scalar(buf, t0, d);
      } else {
        std::memcpy(tmp, d, s0);
        byteswap_inplace(tmp, 1, s0);
        buf.append(reinterpret_cast<const char*>(tmp), s0);
      }
      d += s0;
      const std::size_t is = scalar_size(p.type);
      for (std::int64_t j = 0; j < n; ++j, d += is) {
        if (enc == Enc::Ascii) {
          buf += ' ';
          append_scalar(buf, p.type, d);
        } else {
          std::memcpy(tmp, d, is);
          byteswap_inplace(tmp, 1, is);
          buf.append(reinterpret_cast<const char*>(tmp), is);
        }
      }
    }
    if (enc == Enc::Ascii) buf += '\n';
    out.flush_if_large(buf);
  }
  out.write(buf);
}

}  // namespace

void write_ply(const std::string& path, const PointCloud& c, const std::string& encoding,
               WriteReport& rep) {
  Enc enc;
  std::string enc_name = encoding;
  const auto* ex = dynamic_cast<const PlyExtras*>(c.meta.extras.get());
  if (enc_name.empty())
    enc_name = (ex && !c.meta.encoding.empty()) ? c.meta.encoding : "binary_little_endian";
  if (enc_name == "ascii")
    enc = Enc::Ascii;
  else if (enc_name == "binary_little_endian" || enc_name == "binary")
    enc = Enc::BinLE, enc_name = "binary_little_endian";
  else if (enc_name == "binary_big_endian")
    enc = Enc::BinBE;
  else
    throw UsageError("unknown PLY encoding '" + encoding +
                     "' (ascii, binary_little_endian, binary_big_endian)");

  const std::size_t n = c.size();
  std::vector<double> pos[3];
  output_coords(c, pos[0], pos[1], pos[2]);

  // Vertex columns: the file's own order and types when the cloud came from a PLY file.
  std::vector<VertexColumn> cols;
  std::vector<bool> used(c.attributes.size(), false);
  auto attr_index = [&](const std::string& name) -> int {
    for (std::size_t i = 0; i < c.attributes.size(); ++i)
      if (!used[i] && c.attributes[i].name == name) return static_cast<int>(i);
    return -1;
  };
  if (ex) {
    for (const auto& p : ex->vertex_props) {
      const int a = p.name == "x" ? 0 : (p.name == "y" ? 1 : (p.name == "z" ? 2 : -1));
      if (a >= 0) {
        cols.push_back({p.name, p.type, a, nullptr});
        continue;
      }
      const int ai = attr_index(p.name);
      if (ai < 0) continue;  // removed from the cloud
      used[ai] = true;
      cols.push_back({p.name, c.attributes[ai].type, -1, &c.attributes[ai]});
    }
  } else {
    const bool f32 = all_float_exact(pos[0]) && all_float_exact(pos[1]) && all_float_exact(pos[2]);
    const ScalarType t = f32 ? ScalarType::Float32 : ScalarType::Float64;
    cols.push_back({"x", t, 0, nullptr});
    cols.push_back({"y", t, 1, nullptr});
    cols.push_back({"z", t, 2, nullptr});
  }
  for (std::size_t i = 0; i < c.attributes.size(); ++i) {
    if (used[i]) continue;
    std::string nm = clean_name(c.attributes[i].name);
    if (nm == "x" || nm == "y" || nm == "z") nm += "_attr";
    cols.push_back({nm, c.attributes[i].type, -1, &c.attributes[i]});
  }

  // Header.
  std::string hdr = "ply\nformat " + enc_name + " 1.0\n";
  std::vector<std::string> seen;
  if (ex) {
    for (const auto& l : ex->header_lines) {
      hdr += l + "\n";
      if (l.rfind("comment", 0) == 0) seen.push_back(l.size() > 8 ? l.substr(8) : std::string());
    }
  }
  for (const auto& cm : c.meta.comments)
    if (std::find(seen.begin(), seen.end(), cm) == seen.end()) {
      std::string one = cm;
      std::replace(one.begin(), one.end(), '\n', ' ');
      hdr += "comment " + one + "\n";
    }

  // Elements: the PLY file's own list, or the vertex and another mesh's faces (OFF, OBJ).
  std::vector<PlyElement> built_elements;
  const std::vector<PlyElement>* elems = ex ? &ex->elements : nullptr;
  std::size_t vindex = ex ? ex->vertex_index : 0;
  if (!ex) {
    PlyElement v;
    v.name = "vertex";
    built_elements.push_back(v);
    std::vector<std::uint32_t> fstart;
    std::vector<std::int64_t> findex;
    report_foreign_extras(c, Format::Ply, rep);
    if (mesh_faces(c, fstart, findex)) {  // an OFF or OBJ mesh's faces
      PlyElement fe;
      fe.name = "face";
      const std::size_t nf = fstart.size() - 1;
      fe.count = nf;
      fe.props.push_back({"vertex_indices", ScalarType::Int32, true, ScalarType::UInt8});
      bool big = false;
      for (std::size_t k = 0; k < nf; ++k) big = big || fstart[k + 1] - fstart[k] > 255;
      if (big) fe.props[0].count_type = ScalarType::UInt32;
      for (std::size_t k = 0; k < nf; ++k) {
        const std::uint32_t m = fstart[k + 1] - fstart[k];
        std::uint8_t tmp[8];
        store_as(fe.props[0].count_type, m, tmp);
        fe.data.insert(fe.data.end(), tmp, tmp + scalar_size(fe.props[0].count_type));
        for (std::uint32_t j = fstart[k]; j < fstart[k + 1]; ++j) {
          const std::int32_t idx = static_cast<std::int32_t>(findex[j]);
          const auto* pb = reinterpret_cast<const std::uint8_t*>(&idx);
          fe.data.insert(fe.data.end(), pb, pb + 4);
        }
      }
      built_elements.push_back(std::move(fe));
      if (const auto* oe = dynamic_cast<const OffExtras*>(c.meta.extras.get())) {
        bool rest = false;
        for (const auto& r : oe->face_rest) rest = rest || !r.empty();
        if (rest) rep.dropped.push_back("per-face colours of the OFF file");
      }
    }
    elems = &built_elements;
  }
  for (std::size_t ei = 0; ei < elems->size(); ++ei) {
    const PlyElement& e = (*elems)[ei];
    if (ei == vindex) {
      hdr += "element vertex " + std::to_string(n) + "\n";
      for (const auto& col : cols)
        hdr += std::string("property ") + ply_type_name(col.type) + " " + col.name + "\n";
      continue;
    }
    hdr += "element " + e.name + " " + std::to_string(e.count) + "\n";
    for (const auto& p : e.props) {
      if (p.is_list)
        hdr += std::string("property list ") + ply_type_name(p.count_type) + " " +
               ply_type_name(p.type) + " " + p.name + "\n";
      else
        hdr += std::string("property ") + ply_type_name(p.type) + " " + p.name + "\n";
    }
  }
  hdr += "end_header\n";

  AtomicFile out(path);
  out.write(hdr);
  const bool swap = enc == Enc::BinBE ? host_is_little_endian() : !host_is_little_endian();
  for (std::size_t ei = 0; ei < elems->size(); ++ei) {
    if (ei != vindex) {
      write_element(out, (*elems)[ei], enc);
      continue;
    }
    std::string buf;
    if (enc == Enc::Ascii) {
      std::uint8_t tmp[8];
      for (std::size_t i = 0; i < n; ++i) {
        for (std::size_t k = 0; k < cols.size(); ++k) {
          if (k) buf += ' ';
          const VertexColumn& col = cols[k];
          if (col.axis >= 0) {
            store_as(col.type, pos[col.axis][i], tmp);
            append_scalar(buf, col.type, tmp);
          } else {
            append_scalar(buf, col.type, col.attr->bytes.data() + i * scalar_size(col.type));
          }
        }
        buf += '\n';
        out.flush_if_large(buf);
      }
    } else {
      std::size_t rec = 0;
      for (const auto& col : cols) rec += scalar_size(col.type);
      const std::size_t chunk =
          std::max<std::size_t>(1, (1u << 20) / std::max<std::size_t>(rec, 1));
      std::vector<std::uint8_t> blk;
      for (std::size_t i0 = 0; i0 < n; i0 += chunk) {
        const std::size_t m = std::min(chunk, n - i0);
        blk.assign(m * rec, 0);
        std::size_t at = 0;
        for (const auto& col : cols) {
          const std::size_t s = scalar_size(col.type);
          for (std::size_t i = 0; i < m; ++i) {
            std::uint8_t* d = blk.data() + i * rec + at;
            if (col.axis >= 0) {
              const double v = pos[col.axis][i0 + i];
              if (col.type == ScalarType::Float64)
                std::memcpy(d, &v, 8);
              else if (col.type == ScalarType::Float32) {
                const float fv = static_cast<float>(v);
                std::memcpy(d, &fv, 4);
              } else
                store_as(col.type, v, d);
            } else {
              std::memcpy(d, col.attr->bytes.data() + (i0 + i) * s, s);
            }
            if (swap) byteswap_inplace(d, 1, s);
          }
          at += s;
        }
        out.write(blk.data(), blk.size());
      }
    }
    out.write(buf);
  }
  out.commit();
}

}  // namespace simfilter::io
