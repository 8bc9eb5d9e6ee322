// pcd.cpp: PCD v0.7 (PCL) reader and writer: ascii, binary and binary_compressed (LZF over a
// column-major layout); organized clouds keep width, height, viewpoint and their NaN points.
#include <algorithm>
#include <cmath>

#include "io/formats.hpp"

namespace simfilter::io {

namespace {

const char* kPcdBanner = ".PCD v0.7 - Point Cloud Data file format";

bool pcd_scalar(char type, int size, ScalarType& t) {
  if (type == 'F' && size == 4)
    t = ScalarType::Float32;
  else if (type == 'F' && size == 8)
    t = ScalarType::Float64;
  else if (type == 'I' && size == 1)
    t = ScalarType::Int8;
  else if (type == 'I' && size == 2)
    t = ScalarType::Int16;
  else if (type == 'I' && size == 4)
    t = ScalarType::Int32;
  else if (type == 'I' && size == 8)
    t = ScalarType::Int64;
  else if (type == 'U' && size == 1)
    t = ScalarType::UInt8;
  else if (type == 'U' && size == 2)
    t = ScalarType::UInt16;
  else if (type == 'U' && size == 4)
    t = ScalarType::UInt32;
  else if (type == 'U' && size == 8)
    t = ScalarType::UInt64;
  else
    return false;
  return true;
}

PcdField field_of(const std::string& name, ScalarType t) {
  PcdField f;
  f.name = name;
  f.size = static_cast<int>(scalar_size(t));
  f.type = is_float_type(t) ? 'F'
           : (t == ScalarType::Int8 || t == ScalarType::Int16 || t == ScalarType::Int32 ||
              t == ScalarType::Int64)
               ? 'I'
               : 'U';
  return f;
}

/// Attribute name of component k of field number fi (padding fields "_" get unique names).
std::string component_name(const PcdField& f, std::size_t fi, int k) {
  std::string base = f.name == "_" ? "_pad" + std::to_string(fi) : f.name;
  return f.count == 1 ? base : base + "_" + std::to_string(k);
}

int axis_of(const PcdField& f) {
  if (f.count != 1) return -1;
  return f.name == "x" ? 0 : (f.name == "y" ? 1 : (f.name == "z" ? 2 : -1));
}

/// One column of the packed layout: where it lives in a record and where its values go.
struct Column {
  ScalarType type;
  std::size_t offset;  ///< in the row-major record
  int axis;            ///< 0..2 or -1
  std::size_t attr;    ///< index in cloud.attributes when axis < 0
};

}  // namespace

PointCloud read_pcd(const FileBuffer& f) {
  const char* b = f.chars();
  LineCursor lc(b, b + f.size());
  std::string_view line;
  auto ex = std::make_shared<PcdExtras>();
  std::vector<std::string> comments;
  std::vector<std::string_view> sizes, types, counts;
  bool have_fields = false, have_width = false, have_data = false;
  std::uint64_t points = 0;
  bool have_points = false;
  std::string data;
  while (lc.next(line)) {
    const std::string where = at_line(lc.line()) + ": ";
    Tokenizer tk(line);
    std::string_view kw;
    if (!tk.next(kw)) continue;
    if (kw[0] == '#') {
      std::string_view rest = line.substr(line.find('#') + 1);
      if (!rest.empty() && rest[0] == ' ') rest.remove_prefix(1);
      comments.emplace_back(rest);
      continue;
    }
    auto toks = split_ws(line);
    toks.erase(toks.begin());
    if (kw == "VERSION") {
      if (toks.size() != 1) fail(f.path, where + "expected 'VERSION <v>'");
      ex->version = std::string(toks[0]);
    } else if (kw == "FIELDS" || kw == "COLUMNS") {
      if (toks.empty()) fail(f.path, where + "FIELDS lists no field");
      for (auto t : toks) {
        PcdField pf;
        pf.name = std::string(t);
        for (const auto& o : ex->fields)
          if (o.name == pf.name && pf.name != "_")
            fail(f.path, where + "field '" + pf.name + "' named twice");
        ex->fields.push_back(pf);
      }
      have_fields = true;
    } else if (kw == "SIZE") {
      sizes = toks;
    } else if (kw == "TYPE") {
      types = toks;
    } else if (kw == "COUNT") {
      counts = toks;
    } else if (kw == "WIDTH") {
      if (toks.size() != 1 || !parse_int(toks[0], ex->width))
        fail(f.path, where + "WIDTH must be a non-negative integer");
      have_width = true;
    } else if (kw == "HEIGHT") {
      if (toks.size() != 1 || !parse_int(toks[0], ex->height))
        fail(f.path, where + "HEIGHT must be a non-negative integer");
    } else if (kw == "VIEWPOINT") {
      if (toks.size() != 7)
        fail(f.path, where + "VIEWPOINT needs 7 numbers (tx ty tz qw qx qy qz)");
      std::string vp;
      for (auto t : toks) {
        double d;
        if (!parse_double(t, d))
          fail(f.path, where + "VIEWPOINT value '" + std::string(t) + "' is not a number");
        vp += (vp.empty() ? "" : " ") + std::string(t);
      }
      ex->viewpoint = vp;
    } else if (kw == "POINTS") {
      if (toks.size() != 1 || !parse_int(toks[0], points))
        fail(f.path, where + "POINTS must be a non-negative integer");
      have_points = true;
    } else if (kw == "DATA") {
      if (toks.size() != 1) fail(f.path, where + "expected 'DATA ascii|binary|binary_compressed'");
      data = std::string(toks[0]);
      if (data != "ascii" && data != "binary" && data != "binary_compressed")
        fail(f.path, where + "unknown DATA encoding '" + data + "'");
      have_data = true;
      break;
    } else {
      if (!have_fields && lc.line() == 1)
        fail(f.path, at_byte(0) + ": not a PCD file (no '# .PCD' or VERSION header)");
      fail(f.path, where + "unknown header keyword '" + std::string(kw.substr(0, 30)) + "'");
    }
  }
  if (!have_data) fail(f.path, "missing DATA line (the header never ends)");
  if (!have_fields) fail(f.path, "missing FIELDS line in the header");
  const std::size_t nf = ex->fields.size();
  if (sizes.size() != nf)
    fail(f.path, "SIZE has " + std::to_string(sizes.size()) + " entries for " + std::to_string(nf) +
                     " fields");
  if (types.size() != nf)
    fail(f.path, "TYPE has " + std::to_string(types.size()) + " entries for " + std::to_string(nf) +
                     " fields");
  if (!counts.empty() && counts.size() != nf)
    fail(f.path, "COUNT has " + std::to_string(counts.size()) + " entries for " +
                     std::to_string(nf) + " fields");
  std::vector<ScalarType> ftype(nf);
  std::size_t point_size = 0, values = 0;
  for (std::size_t i = 0; i < nf; ++i) {
    PcdField& pf = ex->fields[i];
    if (!parse_int(sizes[i], pf.size))
      fail(f.path, "SIZE entry '" + std::string(sizes[i]) + "' is not an integer");
    if (types[i].size() != 1)
      fail(f.path, "TYPE entry '" + std::string(types[i]) + "' is not F, I or U");
    pf.type = types[i][0];
    if (!counts.empty() && (!parse_int(counts[i], pf.count) || pf.count < 1 || pf.count > 1000000))
      fail(f.path, "COUNT entry '" + std::string(counts[i]) + "' is not a positive integer");
    if (!pcd_scalar(pf.type, pf.size, ftype[i]))
      fail(f.path, "unknown field type " + std::string(1, pf.type) + " of size " +
                       std::to_string(pf.size) + " for field '" + pf.name + "'");
    point_size += static_cast<std::size_t>(pf.size) * pf.count;
    values += pf.count;
  }
  if (!have_width) fail(f.path, "missing WIDTH line in the header");
  if (!have_points) points = ex->width * ex->height;
  if (ex->width * ex->height != points)
    fail(f.path, "POINTS " + std::to_string(points) + " differs from WIDTH x HEIGHT = " +
                     std::to_string(ex->width) + " x " + std::to_string(ex->height));
  int axis_field[3] = {-1, -1, -1};
  for (std::size_t i = 0; i < nf; ++i)
    if (axis_of(ex->fields[i]) >= 0) axis_field[axis_of(ex->fields[i])] = static_cast<int>(i);
  for (int a = 0; a < 3; ++a)
    if (axis_field[a] < 0)
      fail(f.path, std::string("no field '") + "xyz"[a] + "' (PCD needs x y z)");

  const std::size_t body = lc.consumed();
  const std::size_t left = f.size() - body;
  // Check the point count against the bytes present before allocating anything.
  if (data == "binary" && points > left / std::max<std::size_t>(point_size, 1))
    fail(f.path, at_byte(body) + ": " + std::to_string(points) + " points of " +
                     std::to_string(point_size) + " bytes need " +
                     std::to_string(points * point_size) + " bytes, only " + std::to_string(left) +
                     " follow the header (truncated file?)");
  if (data == "ascii" && points > (left + 1) / (2 * values))
    fail(f.path, at_byte(body) + ": " + std::to_string(points) + " points cannot fit in the " +
                     std::to_string(left) + " bytes that follow the header (truncated file?)");
  std::vector<std::uint8_t> unpacked;
  if (data == "binary_compressed") {
    if (left < 8) fail(f.path, at_byte(body) + ": missing the compressed/uncompressed sizes");
    const std::uint32_t csize = load_le<std::uint32_t>(f.bytes.data() + body);
    const std::uint32_t usize = load_le<std::uint32_t>(f.bytes.data() + body + 4);
    if (csize > left - 8)
      fail(f.path, at_byte(body) + ": compressed size " + std::to_string(csize) + " exceeds the " +
                       std::to_string(left - 8) + " bytes present (truncated file?)");
    if (static_cast<std::uint64_t>(usize) != points * point_size)
      fail(f.path, at_byte(body + 4) + ": uncompressed size " + std::to_string(usize) +
                       " differs from " + std::to_string(points) + " points x " +
                       std::to_string(point_size) + " bytes");
    // LZF expands at most ~256x here (a 3-byte reference makes 264 bytes): bound before allocating.
    if (usize > static_cast<std::uint64_t>(csize) * 100 + 64)
      fail(f.path, at_byte(body + 4) + ": uncompressed size " + std::to_string(usize) +
                       " is impossible for " + std::to_string(csize) + " compressed bytes");
    unpacked.resize(usize);
    std::string why;
    if (!lzf_decompress(f.bytes.data() + body + 8, csize, unpacked.data(), usize, &why))
      fail(f.path, at_byte(body + 8) + ": corrupt LZF data: " + why);
  }

  PointCloud c;
  const std::size_t n = static_cast<std::size_t>(points);
  std::vector<Column> cols;
  std::size_t off = 0;
  for (std::size_t i = 0; i < nf; ++i) {
    const PcdField& pf = ex->fields[i];
    for (int k = 0; k < pf.count; ++k) {
      Column col{ftype[i], off, axis_of(pf), 0};
      if (col.axis < 0) {
        Attribute a;
        a.name = component_name(pf, i, k);
        a.type = ftype[i];
        a.bytes.resize(n * scalar_size(a.type));
        col.attr = c.attributes.size();
        c.attributes.push_back(std::move(a));
      }
      cols.push_back(col);
      off += static_cast<std::size_t>(pf.size);
    }
  }
  std::vector<double> pos[3];
  for (auto& v : pos) v.resize(n);
  const bool swap = !host_is_little_endian();  // PCD binary data is little endian
  if (data == "ascii") {
    LineCursor dl(b + body, b + f.size(), lc.line() + 1);
    std::string_view l;
    std::size_t i = 0;
    std::uint8_t tmp[8];
    while (i < n && dl.next(l)) {
      Tokenizer tk(l);
      std::string_view tok;
      std::size_t k = 0;
      for (; k < cols.size() && tk.next(tok); ++k) {
        const Column& col = cols[k];
        std::uint8_t* d =
            col.axis >= 0 ? tmp : c.attributes[col.attr].bytes.data() + i * scalar_size(col.type);
        if (!parse_scalar(tok, col.type, d))
          fail(f.path, at_line(dl.line()) + ": value " + std::to_string(k + 1) + " '" +
                           std::string(tok.substr(0, 40)) + "' is not a valid " +
                           scalar_name(col.type));
        if (col.axis >= 0) pos[col.axis][i] = scalar_to_double(col.type, tmp);
      }
      if (k == 0) continue;  // blank line
      if (k < cols.size() || tk.next(tok))
        fail(f.path, at_line(dl.line()) + ": expected " + std::to_string(cols.size()) +
                         " values per point");
      ++i;
    }
    if (i < n)
      fail(f.path, at_line(dl.line()) + ": file ends after " + std::to_string(i) + " of " +
                       std::to_string(n) + " points");
  } else {
    const bool column_major = data == "binary_compressed";
    const std::uint8_t* src = column_major ? unpacked.data() : f.bytes.data() + body;
    for (const Column& col : cols) {
      const std::size_t s = scalar_size(col.type);
      // Row-major: value i at i * point_size + offset; column-major: the field's block.
      const std::uint8_t* base = column_major ? src + col.offset * n : src + col.offset;
      const std::size_t stride = column_major ? s : point_size;
      if (col.axis >= 0) {
        std::uint8_t tmp[8];
        double* out = pos[col.axis].data();
        for (std::size_t i = 0; i < n; ++i) {
          std::memcpy(tmp, base + i * stride, s);
          if (swap) byteswap_inplace(tmp, 1, s);
          out[i] = scalar_to_double(col.type, tmp);
        }
      } else {
        std::uint8_t* d = c.attributes[col.attr].bytes.data();
        if (stride == s)
          std::memcpy(d, base, n * s);
        else
          for (std::size_t i = 0; i < n; ++i) std::memcpy(d + i * s, base + i * stride, s);
        if (swap) byteswap_inplace(d, n, s);
      }
    }
  }
  set_positions(c, std::move(pos[0]), std::move(pos[1]), std::move(pos[2]));
  c.meta.format = Format::Pcd;
  c.meta.encoding = data;
  c.meta.comments = std::move(comments);
  c.meta.extras = ex;
  return c;
}

void write_pcd(const std::string& path, const PointCloud& c, const std::string& encoding,
               WriteReport& rep) {
  const auto* ex = dynamic_cast<const PcdExtras*>(c.meta.extras.get());
  std::string enc =
      encoding.empty() ? (ex && !c.meta.encoding.empty() ? c.meta.encoding : "binary") : encoding;
  if (enc != "ascii" && enc != "binary" && enc != "binary_compressed")
    throw UsageError("unknown PCD encoding '" + encoding + "' (ascii, binary, binary_compressed)");
  if (!ex) report_foreign_extras(c, Format::Pcd, rep);
  const std::size_t n = c.size();
  std::vector<double> pos[3];
  output_coords(c, pos[0], pos[1], pos[2]);

  // Fields: the PCD file's own layout where the cloud still has its columns, then the rest.
  std::vector<PcdField> fields;
  std::vector<Column> cols;
  std::vector<bool> used(c.attributes.size(), false);
  auto find_attr = [&](const std::string& name) -> int {
    for (std::size_t i = 0; i < c.attributes.size(); ++i)
      if (!used[i] && c.attributes[i].name == name) return static_cast<int>(i);
    return -1;
  };
  std::size_t off = 0;
  auto add_col = [&](ScalarType t, int axis, std::size_t attr) {
    cols.push_back({t, off, axis, attr});
    off += scalar_size(t);
  };
  bool have_axis[3] = {false, false, false};
  const bool f32 = all_float_exact(pos[0]) && all_float_exact(pos[1]) && all_float_exact(pos[2]);
  if (ex) {
    for (std::size_t fi = 0; fi < ex->fields.size(); ++fi) {
      const PcdField& pf = ex->fields[fi];
      const int a = axis_of(pf);
      if (a >= 0) {
        const ScalarType t = pf.size == 8 ? ScalarType::Float64 : ScalarType::Float32;
        fields.push_back(field_of(pf.name, t));
        add_col(t, a, 0);
        have_axis[a] = true;
        continue;
      }
      std::vector<int> idx;
      for (int k = 0; k < pf.count; ++k) idx.push_back(find_attr(component_name(pf, fi, k)));
      bool ok = std::all_of(idx.begin(), idx.end(), [](int v) { return v >= 0; });
      for (int v : idx) ok = ok && c.attributes[v].type == c.attributes[idx[0]].type;
      if (!ok) continue;  // gone or changed: written below as separate fields if present
      PcdField nfld = field_of(pf.name, c.attributes[idx[0]].type);
      nfld.count = pf.count;
      fields.push_back(nfld);
      for (int v : idx) {
        used[v] = true;
        add_col(c.attributes[v].type, -1, static_cast<std::size_t>(v));
      }
    }
  }
  for (int a = 0; a < 3; ++a)
    if (!have_axis[a]) {
      const ScalarType t = f32 ? ScalarType::Float32 : ScalarType::Float64;
      fields.insert(fields.begin() + a, field_of(std::string(1, "xyz"[a]), t));
      // Coordinates first: shift the offsets of the columns already placed.
      for (auto& col : cols) col.offset += scalar_size(t);
      cols.insert(cols.begin() + a, Column{t, 0, a, 0});
      std::size_t o = 0;
      for (auto& col : cols) {
        col.offset = o;
        o += scalar_size(col.type);
      }
      off = o;
    }
  for (std::size_t i = 0; i < c.attributes.size(); ++i) {
    if (used[i]) continue;
    std::string nm = c.attributes[i].name;
    std::replace(nm.begin(), nm.end(), ' ', '_');
    fields.push_back(field_of(nm, c.attributes[i].type));
    add_col(c.attributes[i].type, -1, i);
  }
  const std::size_t point_size = off;
  std::uint64_t width = n, height = 1;
  if (ex && ex->width * ex->height == n) {
    width = ex->width;
    height = ex->height;
  } else if (ex && ex->height > 1) {
    rep.dropped.push_back("PCD organized layout (point count changed)");
  }

  std::string hdr;
  const bool banner = std::find(c.meta.comments.begin(), c.meta.comments.end(), kPcdBanner) !=
                      c.meta.comments.end();
  if (!banner) hdr += std::string("# ") + kPcdBanner + "\n";
  for (const auto& cm : c.meta.comments) {
    std::string one = cm;
    std::replace(one.begin(), one.end(), '\n', ' ');
    hdr += "# " + one + "\n";
  }
  hdr += "VERSION 0.7\nFIELDS";
  for (const auto& fl : fields) hdr += " " + fl.name;
  hdr += "\nSIZE";
  for (const auto& fl : fields) hdr += " " + std::to_string(fl.size);
  hdr += "\nTYPE";
  for (const auto& fl : fields) hdr += std::string(" ") + fl.type;
  hdr += "\nCOUNT";
  for (const auto& fl : fields) hdr += " " + std::to_string(fl.count);
  hdr += "\nWIDTH " + std::to_string(width) + "\nHEIGHT " + std::to_string(height) +
         "\nVIEWPOINT " + (ex ? ex->viewpoint : std::string("0 0 0 1 0 0 0")) + "\nPOINTS " +
         std::to_string(n) + "\nDATA " + enc + "\n";

  // One value of column col for point i, native order, into d.
  auto value = [&](const Column& col, std::size_t i, std::uint8_t* d) {
    const std::size_t s = scalar_size(col.type);
    if (col.axis >= 0) {
      const double v = pos[col.axis][i];
      if (col.type == ScalarType::Float64)
        std::memcpy(d, &v, 8);
      else {
        const float fv = static_cast<float>(v);
        std::memcpy(d, &fv, 4);
      }
    } else {
      std::memcpy(d, c.attributes[col.attr].bytes.data() + i * s, s);
    }
  };
  const bool swap = !host_is_little_endian();
  AtomicFile out(path);
  out.write(hdr);
  if (enc == "ascii") {
    std::string buf;
    std::uint8_t tmp[8];
    for (std::size_t i = 0; i < n; ++i) {
      for (std::size_t k = 0; k < cols.size(); ++k) {
        if (k) buf += ' ';
        value(cols[k], i, tmp);
        append_scalar(buf, cols[k].type, tmp);
      }
      buf += '\n';
      out.flush_if_large(buf);
    }
    out.write(buf);
  } else if (enc == "binary") {
    const std::size_t chunk =
        std::max<std::size_t>(1, (1u << 20) / std::max<std::size_t>(point_size, 1));
    std::vector<std::uint8_t> blk;
    for (std::size_t i0 = 0; i0 < n; i0 += chunk) {
      const std::size_t m = std::min(chunk, n - i0);
      blk.assign(m * point_size, 0);
      for (const Column& col : cols)
        for (std::size_t i = 0; i < m; ++i) {
          std::uint8_t* d = blk.data() + i * point_size + col.offset;
          value(col, i0 + i, d);
          if (swap) byteswap_inplace(d, 1, scalar_size(col.type));
        }
      out.write(blk.data(), blk.size());
    }
  } else {
    if (static_cast<std::uint64_t>(n) * point_size > 0xffffffffull)
      fail(path, "cloud too large for PCD binary_compressed (over 4 GiB uncompressed); use binary");
    std::vector<std::uint8_t> raw(n * point_size);
    for (const Column& col : cols) {
      const std::size_t s = scalar_size(col.type);
      std::uint8_t* base = raw.data() + col.offset * n;
      for (std::size_t i = 0; i < n; ++i) value(col, i, base + i * s);
      if (swap) byteswap_inplace(base, n, s);
    }
    const std::vector<std::uint8_t> z = lzf_compress(raw.data(), raw.size());
    std::uint8_t sz[8];
    store_le<std::uint32_t>(sz, static_cast<std::uint32_t>(z.size()));
    store_le<std::uint32_t>(sz + 4, static_cast<std::uint32_t>(raw.size()));
    out.write(sz, 8);
    out.write(z.data(), z.size());
  }
  out.commit();
}

}  // namespace simfilter::io
