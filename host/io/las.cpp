// las.cpp: LAS 1.0-1.4 reader and writer, uncompressed, point data formats 0-10. Every standard
// field becomes a named attribute (bit fields split), extra bytes are kept (named from the
// Extra Bytes VLR), VLRs and EVLRs are kept verbatim, and writing re-quantises with the file's
// scale and offset, so an unmodified cloud writes back its point records byte for byte.
#include <algorithm>
#include <cmath>
#include <limits>

#include "io/formats.hpp"

namespace simfilter::io {

namespace {

struct LasField {
  const char* name;
  ScalarType type;
  std::uint16_t offset;
  std::uint8_t shift = 0;
  std::uint8_t bits = 0;  ///< 0: the whole value; else a bit field of a uint8
};

constexpr ScalarType U8 = ScalarType::UInt8, I8 = ScalarType::Int8, U16 = ScalarType::UInt16,
                     I16 = ScalarType::Int16, U32 = ScalarType::UInt32, U64 = ScalarType::UInt64,
                     F32 = ScalarType::Float32, F64 = ScalarType::Float64;

const int kBaseSize[11] = {20, 28, 26, 34, 57, 63, 30, 36, 38, 59, 67};

/// Every field of a point data format but X, Y, Z.
std::vector<LasField> las_fields(int fmt) {
  std::vector<LasField> f;
  f.push_back({"intensity", U16, 12});
  if (fmt <= 5) {
    f.push_back({"return_number", U8, 14, 0, 3});
    f.push_back({"number_of_returns", U8, 14, 3, 3});
    f.push_back({"scan_direction_flag", U8, 14, 6, 1});
    f.push_back({"edge_of_flight_line", U8, 14, 7, 1});
    f.push_back({"classification", U8, 15, 0, 5});
    f.push_back({"synthetic", U8, 15, 5, 1});
    f.push_back({"key_point", U8, 15, 6, 1});
    f.push_back({"withheld", U8, 15, 7, 1});
    f.push_back({"scan_angle_rank", I8, 16});
    f.push_back({"user_data", U8, 17});
    f.push_back({"point_source_id", U16, 18});
  } else {
    f.push_back({"return_number", U8, 14, 0, 4});
    f.push_back({"number_of_returns", U8, 14, 4, 4});
    f.push_back({"synthetic", U8, 15, 0, 1});
    f.push_back({"key_point", U8, 15, 1, 1});
    f.push_back({"withheld", U8, 15, 2, 1});
    f.push_back({"overlap", U8, 15, 3, 1});
    f.push_back({"scanner_channel", U8, 15, 4, 2});
    f.push_back({"scan_direction_flag", U8, 15, 6, 1});
    f.push_back({"edge_of_flight_line", U8, 15, 7, 1});
    f.push_back({"classification", U8, 16});
    f.push_back({"user_data", U8, 17});
    f.push_back({"scan_angle", I16, 18});
    f.push_back({"point_source_id", U16, 20});
    f.push_back({"gps_time", F64, 22});
  }
  auto rgb = [&](std::uint16_t at) {
    f.push_back({"red", U16, at});
    f.push_back({"green", U16, static_cast<std::uint16_t>(at + 2)});
    f.push_back({"blue", U16, static_cast<std::uint16_t>(at + 4)});
  };
  auto wave = [&](std::uint16_t at) {
    f.push_back({"wave_packet_descriptor_index", U8, at});
    f.push_back({"byte_offset_to_waveform_data", U64, static_cast<std::uint16_t>(at + 1)});
    f.push_back({"waveform_packet_size", U32, static_cast<std::uint16_t>(at + 9)});
    f.push_back({"return_point_waveform_location", F32, static_cast<std::uint16_t>(at + 13)});
    f.push_back({"x_t", F32, static_cast<std::uint16_t>(at + 17)});
    f.push_back({"y_t", F32, static_cast<std::uint16_t>(at + 21)});
    f.push_back({"z_t", F32, static_cast<std::uint16_t>(at + 25)});
  };
  switch (fmt) {
    case 1:
      f.push_back({"gps_time", F64, 20});
      break;
    case 2:
      rgb(20);
      break;
    case 3:
      f.push_back({"gps_time", F64, 20});
      rgb(28);
      break;
    case 4:
      f.push_back({"gps_time", F64, 20});
      wave(28);
      break;
    case 5:
      f.push_back({"gps_time", F64, 20});
      rgb(28);
      wave(34);
      break;
    case 7:
      rgb(30);
      break;
    case 8:
      rgb(30);
      f.push_back({"nir", U16, 36});
      break;
    case 9:
      wave(30);
      break;
    case 10:
      rgb(30);
      f.push_back({"nir", U16, 36});
      wave(38);
      break;
    default:
      break;
  }
  return f;
}

struct ExtraCol {
  std::string name;
  ScalarType type;
  std::size_t offset;  ///< within the extra bytes
};

std::string fixed_string(const std::uint8_t* p, std::size_t n) {
  std::size_t k = 0;
  while (k < n && p[k]) ++k;
  std::string s(reinterpret_cast<const char*>(p), k);
  while (!s.empty() && s.back() == ' ') s.pop_back();
  return s;
}

bool eb_type(int dt, ScalarType& t) {
  static const ScalarType kT[10] = {
      U8, I8, U16, I16, U32, ScalarType::Int32, U64, ScalarType::Int64, F32, F64};
  if (dt < 1 || dt > 10) return false;
  t = kT[dt - 1];
  return true;
}

int eb_code(ScalarType t) {
  switch (t) {
    case ScalarType::UInt8:
      return 1;
    case ScalarType::Int8:
      return 2;
    case ScalarType::UInt16:
      return 3;
    case ScalarType::Int16:
      return 4;
    case ScalarType::UInt32:
      return 5;
    case ScalarType::Int32:
      return 6;
    case ScalarType::UInt64:
      return 7;
    case ScalarType::Int64:
      return 8;
    case ScalarType::Float32:
      return 9;
    case ScalarType::Float64:
      return 10;
  }
  return 0;
}

/// Extra-byte columns from an Extra Bytes VLR payload (192-byte descriptors).
std::vector<ExtraCol> parse_extra_bytes(const std::uint8_t* p, std::size_t n, std::size_t extra) {
  std::vector<ExtraCol> cols;
  std::size_t off = 0;
  for (std::size_t d = 0; d + 192 <= n; d += 192) {
    const int dt = p[d + 2];
    const int options = p[d + 3];
    std::string name = fixed_string(p + d + 4, 32);
    if (name.empty()) name = "extra_" + std::to_string(d / 192);
    ScalarType t;
    if (dt == 0) {  // undocumented bytes: options holds their number
      for (int k = 0; k < options && off < extra; ++k, ++off)
        cols.push_back({options == 1 ? name : name + "_" + std::to_string(k), U8, off});
    } else if (dt <= 10 && eb_type(dt, t)) {
      if (off + scalar_size(t) > extra) break;
      cols.push_back({name, t, off});
      off += scalar_size(t);
    } else if (dt <= 30 && eb_type((dt - 1) % 10 + 1, t)) {  // deprecated 2- and 3-arrays
      const int cnt = (dt - 1) / 10 + 1;
      for (int k = 0; k < cnt && off + scalar_size(t) <= extra; ++k, off += scalar_size(t))
        cols.push_back({name + "_" + std::to_string(k), t, off});
    } else {
      break;
    }
  }
  for (; off < extra; ++off) cols.push_back({"extra_byte_" + std::to_string(off), U8, off});
  return cols;
}

/// Appends the descriptors of every Extra Bytes VLR (or EVLR) of a block to `out`.
void collect_extra_bytes(const std::vector<std::uint8_t>& blk, std::size_t count, bool evlr,
                         std::vector<std::uint8_t>& out) {
  std::size_t at = 0;
  const std::size_t hs = evlr ? 60 : 54;
  for (std::size_t k = 0; k < count && at + hs <= blk.size(); ++k) {
    const std::string user = fixed_string(blk.data() + at + 2, 16);
    const std::uint16_t id = load_le<std::uint16_t>(blk.data() + at + 18);
    const std::uint64_t l = evlr ? load_le<std::uint64_t>(blk.data() + at + 20)
                                 : load_le<std::uint16_t>(blk.data() + at + 20);
    if (l > blk.size() - at - hs) return;
    if (user == "LASF_Spec" && id == 4)
      out.insert(out.end(), blk.data() + at + hs,
                 blk.data() + at + hs + static_cast<std::size_t>(l));
    at += hs + static_cast<std::size_t>(l);
  }
}

void put_bits(std::uint8_t* d, const LasField& f, std::uint8_t v) {
  const std::uint8_t mask = static_cast<std::uint8_t>(((1u << f.bits) - 1u) << f.shift);
  *d = static_cast<std::uint8_t>((*d & ~mask) | ((v << f.shift) & mask));
}

}  // namespace

PointCloud read_las(const FileBuffer& f) {
  const std::uint8_t* b = f.bytes.data();
  const std::size_t size = f.size();
  if (size < 4 || std::memcmp(b, "LASF", 4) != 0)
    fail(f.path, at_byte(0) + ": not a LAS file (no 'LASF' signature)");
  if (size < 227)
    fail(f.path, at_byte(size) + ": file ends inside the LAS header (" + std::to_string(size) +
                     " of 227 bytes)");
  auto ex = std::make_shared<LasExtras>();
  const int vmaj = b[24], vmin = b[25];
  if (vmaj != 1 || vmin > 4)
    fail(f.path, at_byte(24) + ": unsupported LAS version " + std::to_string(vmaj) + "." +
                     std::to_string(vmin));
  ex->version_minor = vmin;
  const std::uint16_t header_size = load_le<std::uint16_t>(b + 94);
  const std::uint32_t data_off = load_le<std::uint32_t>(b + 96);
  const std::uint32_t nvlr = load_le<std::uint32_t>(b + 100);
  const int fmt_byte = b[104];
  const std::uint16_t rec = load_le<std::uint16_t>(b + 105);
  std::uint64_t count = load_le<std::uint32_t>(b + 107);
  if (fmt_byte & 0xc0)
    fail(f.path, at_byte(104) +
                     ": compressed LAS (LAZ) is not supported yet; decompress it first, e.g. "
                     "`laszip -i in.laz -o out.las` or `pdal translate in.laz out.las`");
  const int fmt = fmt_byte & 0x3f;
  if (fmt > 10) fail(f.path, at_byte(104) + ": unknown point data format " + std::to_string(fmt));
  if (header_size < 227 || header_size > size)
    fail(f.path, at_byte(94) + ": header size " + std::to_string(header_size) +
                     " is impossible (file has " + std::to_string(size) + " bytes)");
  if (data_off < header_size || data_off > size)
    fail(f.path, at_byte(96) + ": offset to point data " + std::to_string(data_off) +
                     " is outside the file (" + std::to_string(size) + " bytes)");
  if (rec < kBaseSize[fmt])
    fail(f.path, at_byte(105) + ": point record length " + std::to_string(rec) +
                     " is shorter than the " + std::to_string(kBaseSize[fmt]) +
                     " bytes of point format " + std::to_string(fmt));
  std::uint64_t evlr_start = 0;
  std::uint32_t nevlr = 0;
  if (vmin >= 4 && header_size >= 375) {
    const std::uint64_t c64 = load_le<std::uint64_t>(b + 247);
    if (c64 != 0 || fmt >= 6) count = c64;
    evlr_start = load_le<std::uint64_t>(b + 235);
    nevlr = load_le<std::uint32_t>(b + 243);
  }
  if (count > (size - data_off) / rec)
    fail(f.path, at_byte(data_off) + ": the header says " + std::to_string(count) + " points of " +
                     std::to_string(rec) + " bytes (" + std::to_string(count * rec) +
                     " bytes) but only " + std::to_string(size - data_off) +
                     " bytes follow (truncated file or wrong count)");
  ex->header.assign(b, b + header_size);
  ex->vlrs.assign(b + header_size, b + data_off);
  const std::size_t pend = data_off + static_cast<std::size_t>(count) * rec;
  ex->evlrs.assign(b + pend, b + size);
  ex->point_format = fmt;
  ex->record_length = rec;
  ex->points = count;
  for (int a = 0; a < 3; ++a) {
    ex->scale[a] = load_le<double>(b + 131 + 8 * a);
    ex->offset[a] = load_le<double>(b + 155 + 8 * a);
    if (!(ex->scale[a] != 0.0) || !std::isfinite(ex->scale[a]) || !std::isfinite(ex->offset[a]))
      fail(f.path, at_byte(131 + 8 * a) + ": invalid scale/offset for axis " + "xyz"[a]);
  }
  (void)evlr_start;

  // Extra bytes: named from the Extra Bytes VLR (or EVLR) when there is one.
  const std::size_t extra = rec - static_cast<std::size_t>(kBaseSize[fmt]);
  std::vector<ExtraCol> ecols;
  if (extra > 0) {
    std::vector<std::uint8_t> desc;
    collect_extra_bytes(ex->vlrs, nvlr, false, desc);
    if (nevlr && evlr_start == pend) collect_extra_bytes(ex->evlrs, nevlr, true, desc);
    ecols = parse_extra_bytes(desc.data(), desc.size(), extra);
  }

  const std::size_t n = static_cast<std::size_t>(count);
  const std::uint8_t* pts = b + data_off;
  PointCloud c;
  std::vector<double> pos[3];
  for (int a = 0; a < 3; ++a) {
    pos[a].resize(n);
    for (std::size_t i = 0; i < n; ++i)
      pos[a][i] = static_cast<double>(load_le<std::int32_t>(pts + i * rec + 4 * a)) * ex->scale[a] +
                  ex->offset[a];
  }
  const std::vector<LasField> fields = las_fields(fmt);
  for (const LasField& fl : fields) {
    Attribute at;
    at.name = fl.name;
    at.type = fl.type;
    const std::size_t s = scalar_size(fl.type);
    at.bytes.resize(n * s);
    std::uint8_t* d = at.bytes.data();
    if (fl.bits)
      for (std::size_t i = 0; i < n; ++i)
        d[i] = static_cast<std::uint8_t>((pts[i * rec + fl.offset] >> fl.shift) &
                                         ((1u << fl.bits) - 1u));
    else
      for (std::size_t i = 0; i < n; ++i) std::memcpy(d + i * s, pts + i * rec + fl.offset, s);
    if (!host_is_little_endian()) byteswap_inplace(d, n, s);
    c.attributes.push_back(std::move(at));
  }
  for (const ExtraCol& ec : ecols) {
    Attribute at;
    at.name = ec.name;
    for (const auto& o : c.attributes)
      if (o.name == at.name) at.name = "extra_" + ec.name;
    at.type = ec.type;
    const std::size_t s = scalar_size(ec.type);
    at.bytes.resize(n * s);
    for (std::size_t i = 0; i < n; ++i)
      std::memcpy(at.bytes.data() + i * s, pts + i * rec + kBaseSize[fmt] + ec.offset, s);
    if (!host_is_little_endian()) byteswap_inplace(at.bytes.data(), n, s);
    ex->extra_names.push_back(at.name);
    ex->extra_types.push_back(at.type);
    c.attributes.push_back(std::move(at));
  }
  set_positions(c, std::move(pos[0]), std::move(pos[1]), std::move(pos[2]));
  c.meta.format = Format::Las;
  c.meta.encoding = "LAS 1." + std::to_string(vmin) + " point format " + std::to_string(fmt);
  c.meta.extras = ex;
  return c;
}

namespace {

/// Finest power-of-ten scale (down to 1e-9) that holds every coordinate of an axis in int32.
double choose_scale(const std::vector<double>& v, double offset) {
  double m = 0;
  for (double d : v)
    if (std::isfinite(d)) m = std::max(m, std::fabs(d - offset));
  for (int k = 9; k >= -6; --k) {
    const double s = std::pow(10.0, -k);
    if (m / s < 2.0e9) return s;
  }
  return 1e6;
}

void write_header_common(std::vector<std::uint8_t>& h, std::uint64_t n,
                         const std::vector<double> pos[3], const std::vector<std::int32_t> q[3],
                         const double* scale, const double* offset, int fmt, bool update_counts,
                         const Attribute* ret) {
  // Bounding box of the quantised values, as readers will see them.
  for (int a = 0; a < 3; ++a) {
    double lo = INFINITY, hi = -INFINITY;
    for (std::size_t i = 0; i < n; ++i) {
      const double v = q[a][i] * scale[a] + offset[a];
      lo = std::min(lo, v);
      hi = std::max(hi, v);
    }
    if (n == 0) lo = hi = 0;
    store_le<double>(h.data() + 179 + 16 * a, hi);
    store_le<double>(h.data() + 187 + 16 * a, lo);
  }
  (void)pos;
  const bool v14 = h[25] >= 4 && h.size() >= 375;
  const bool legacy_ok = n <= 0xffffffffull && fmt < 6;
  store_le<std::uint32_t>(h.data() + 107, legacy_ok ? static_cast<std::uint32_t>(n) : 0u);
  if (v14) store_le<std::uint64_t>(h.data() + 247, n);
  if (!update_counts) return;
  std::uint64_t by[15] = {0};
  for (std::size_t i = 0; i < n; ++i) {
    const int r = ret ? static_cast<int>(ret->get(i)) : 1;
    if (r >= 1 && r <= 15) ++by[r - 1];
  }
  for (int k = 0; k < 5; ++k)
    store_le<std::uint32_t>(h.data() + 111 + 4 * k, legacy_ok && by[k] <= 0xffffffffull
                                                        ? static_cast<std::uint32_t>(by[k])
                                                        : 0u);
  if (v14)
    for (int k = 0; k < 15; ++k) store_le<std::uint64_t>(h.data() + 255 + 8 * k, by[k]);
}

}  // namespace

void write_las(const std::string& path, const PointCloud& c, WriteReport& rep) {
  const auto* ex = dynamic_cast<const LasExtras*>(c.meta.extras.get());
  const std::size_t n = c.size();
  std::vector<double> pos[3];
  output_coords(c, pos[0], pos[1], pos[2]);
  for (std::size_t i = 0; i < n; ++i)
    for (int a = 0; a < 3; ++a)
      if (!std::isfinite(pos[a][i]))
        fail(path, "point " + std::to_string(i) +
                       " has a NaN or infinite coordinate, which LAS cannot store");

  int fmt;
  std::size_t rec;
  double scale[3], offset[3];
  std::vector<std::uint8_t> header, vlrs, evlrs;
  std::vector<const Attribute*> extra_attrs;  // the extra bytes, in order
  std::vector<bool> used(c.attributes.size(), false);
  auto find_attr = [&](const std::string& name) -> int {
    for (std::size_t i = 0; i < c.attributes.size(); ++i)
      if (!used[i] && c.attributes[i].name == name) return static_cast<int>(i);
    return -1;
  };
  if (ex) {
    fmt = ex->point_format;
    rec = static_cast<std::size_t>(ex->record_length);
    std::copy(ex->scale, ex->scale + 3, scale);
    std::copy(ex->offset, ex->offset + 3, offset);
    header = ex->header;
    vlrs = ex->vlrs;
    evlrs = ex->evlrs;
  } else {
    report_foreign_extras(c, Format::Las, rep);
    const bool rgb = c.find("red") && c.find("green") && c.find("blue");
    const bool gps = c.find("gps_time") != nullptr;
    fmt = rgb ? (gps ? 3 : 2) : (gps ? 1 : 0);
    rec = static_cast<std::size_t>(kBaseSize[fmt]);
    for (int a = 0; a < 3; ++a) {
      offset[a] = std::isfinite(c.origin[a]) ? std::round(c.origin[a]) : 0.0;
      scale[a] = choose_scale(pos[a], offset[a]);
    }
    std::string sc;
    for (int a = 0; a < 3; ++a) {
      sc += a ? " " : "";
      append_double(sc, scale[a]);
    }
    rep.dropped.push_back("exact positions: LAS stores integers, quantised with scale " + sc +
                          " (error <= scale / 2)");
  }
  const std::vector<LasField> fields = las_fields(fmt);
  std::vector<const Attribute*> fattr(fields.size(), nullptr);
  for (std::size_t k = 0; k < fields.size(); ++k) {
    const int ai = find_attr(fields[k].name);
    if (ai >= 0) {
      used[ai] = true;
      fattr[k] = &c.attributes[ai];
    }
  }
  std::vector<ExtraCol> ecols;
  if (ex) {
    const std::size_t extra = rec - static_cast<std::size_t>(kBaseSize[fmt]);
    std::size_t off = 0;
    for (std::size_t k = 0; k < ex->extra_names.size(); ++k) {
      const std::string& nm = ex->extra_names[k];
      const int ai = find_attr(nm);
      const Attribute* a = ai >= 0 ? &c.attributes[ai] : nullptr;
      if (ai >= 0)
        used[ai] = true;
      else
        rep.dropped.push_back("extra bytes '" + nm +
                              "' (no longer in the cloud: written as zeros)");
      extra_attrs.push_back(a);
      const ScalarType t = k < ex->extra_types.size() ? ex->extra_types[k] : U8;  // the file's type
      ecols.push_back({nm, t, off});
      off += scalar_size(t);
    }
    if (off != extra) fail(path, "extra bytes of the cloud no longer match the LAS record layout");
    std::vector<std::string> left;
    for (std::size_t i = 0; i < c.attributes.size(); ++i)
      if (!used[i]) left.push_back(c.attributes[i].name);
    if (!left.empty()) {
      std::string names;
      for (const auto& s : left) names += (names.empty() ? "" : ", ") + s;
      rep.dropped.push_back("attributes not in the LAS record layout: " + names);
    }
  } else {
    // Every other attribute becomes extra bytes, described by an Extra Bytes VLR.
    std::vector<std::uint8_t> desc;
    std::size_t off = 0;
    for (std::size_t i = 0; i < c.attributes.size(); ++i) {
      if (used[i]) continue;
      const Attribute& a = c.attributes[i];
      extra_attrs.push_back(&a);
      ecols.push_back({a.name, a.type, off});
      off += scalar_size(a.type);
      std::uint8_t d[192] = {0};
      d[2] = static_cast<std::uint8_t>(eb_code(a.type));
      std::memcpy(d + 4, a.name.data(), std::min<std::size_t>(a.name.size(), 32));
      if (a.name.size() > 32)
        rep.dropped.push_back("full name of attribute '" + a.name + "' (LAS keeps 32 characters)");
      desc.insert(desc.end(), d, d + 192);
    }
    rec += off;
    if (rec > 0xffff) fail(path, "too many attributes for one LAS point record");
    std::uint32_t nv = 0;
    if (!desc.empty()) {
      std::uint8_t vh[54] = {0};
      std::memcpy(vh + 2, "LASF_Spec", 9);
      store_le<std::uint16_t>(vh + 18, 4);
      store_le<std::uint16_t>(
          vh + 20, static_cast<std::uint16_t>(std::min<std::size_t>(desc.size(), 0xffff)));
      std::memcpy(vh + 22, "extra bytes", 11);
      vlrs.insert(vlrs.end(), vh, vh + 54);
      vlrs.insert(vlrs.end(), desc.begin(), desc.end());
      nv = 1;
    }
    header.assign(227, 0);
    std::memcpy(header.data(), "LASF", 4);
    header[24] = 1;
    header[25] = 2;
    const char sys[] = "simfilter";
    std::memcpy(header.data() + 26, sys, sizeof sys - 1);
    const std::string gen = std::string("simfilter ") + SIMFILTER_VERSION;
    std::memcpy(header.data() + 58, gen.data(), std::min<std::size_t>(gen.size(), 32));
    store_le<std::uint16_t>(header.data() + 94, 227);
    store_le<std::uint32_t>(header.data() + 96, static_cast<std::uint32_t>(227 + vlrs.size()));
    store_le<std::uint32_t>(header.data() + 100, nv);
    header[104] = static_cast<std::uint8_t>(fmt);
    store_le<std::uint16_t>(header.data() + 105, static_cast<std::uint16_t>(rec));
    for (int a = 0; a < 3; ++a) {
      store_le<double>(header.data() + 131 + 8 * a, scale[a]);
      store_le<double>(header.data() + 155 + 8 * a, offset[a]);
    }
  }

  std::vector<std::int32_t> q[3];
  for (int a = 0; a < 3; ++a) {
    q[a].resize(n);
    for (std::size_t i = 0; i < n; ++i) {
      const double v = std::nearbyint((pos[a][i] - offset[a]) / scale[a]);
      if (!(v >= -2147483648.0 && v <= 2147483647.0))
        fail(path, "point " + std::to_string(i) + ": " + "xyz"[a] + " = " +
                       std::to_string(pos[a][i]) + " does not fit a LAS int32 with scale " +
                       std::to_string(scale[a]) + " and offset " + std::to_string(offset[a]));
      q[a][i] = static_cast<std::int32_t>(v);
    }
  }
  const std::uint64_t old_points = ex ? ex->points : 0;
  const Attribute* ret = c.find("return_number");
  // An unmodified cloud keeps its header as it was (bounding box included).
  if (!ex || old_points != n || !positions_unchanged(c))
    write_header_common(header, n, pos, q, scale, offset, fmt, !ex || old_points != n, ret);
  if (ex && old_points != n) {
    // Offsets into the data after the points move with the point block.
    const std::int64_t delta =
        (static_cast<std::int64_t>(n) - static_cast<std::int64_t>(old_points)) *
        static_cast<std::int64_t>(rec);
    auto shift = [&](std::size_t at) {
      if (header.size() < at + 8) return;
      const std::uint64_t v = load_le<std::uint64_t>(header.data() + at);
      if (v)
        store_le<std::uint64_t>(header.data() + at,
                                static_cast<std::uint64_t>(static_cast<std::int64_t>(v) + delta));
    };
    if (header[25] >= 3) shift(227);
    if (header[25] >= 4) shift(235);
  }

  AtomicFile out(path);
  out.write(header.data(), header.size());
  out.write(vlrs.data(), vlrs.size());
  const std::size_t chunk = std::max<std::size_t>(1, (1u << 20) / rec);
  std::vector<std::uint8_t> blk;
  const bool swap = !host_is_little_endian();
  for (std::size_t i0 = 0; i0 < n; i0 += chunk) {
    const std::size_t m = std::min(chunk, n - i0);
    blk.assign(m * rec, 0);
    for (std::size_t i = 0; i < m; ++i) {
      std::uint8_t* r = blk.data() + i * rec;
      for (int a = 0; a < 3; ++a) store_le<std::int32_t>(r + 4 * a, q[a][i0 + i]);
      for (std::size_t k = 0; k < fields.size(); ++k) {
        const LasField& fl = fields[k];
        const Attribute* at = fattr[k];
        if (!at) continue;
        if (fl.bits) {
          put_bits(r + fl.offset, fl,
                   static_cast<std::uint8_t>(std::clamp(at->get(i0 + i), 0.0, 255.0)));
        } else if (at->type == fl.type) {
          const std::size_t s = scalar_size(fl.type);
          std::memcpy(r + fl.offset, at->bytes.data() + (i0 + i) * s, s);
          if (swap) byteswap_inplace(r + fl.offset, 1, s);
        } else {
          store_scalar(fl.type, at->get(i0 + i), r + fl.offset);
          if (swap) byteswap_inplace(r + fl.offset, 1, scalar_size(fl.type));
        }
      }
      for (std::size_t k = 0; k < ecols.size(); ++k) {
        const Attribute* at = extra_attrs[k];
        if (!at) continue;
        const std::size_t s = scalar_size(ecols[k].type);
        std::uint8_t* d = r + kBaseSize[fmt] + ecols[k].offset;
        if (at->type == ecols[k].type) {
          std::memcpy(d, at->bytes.data() + (i0 + i) * s, s);
        } else {
          store_scalar(ecols[k].type, at->get(i0 + i), d);
        }
        if (swap) byteswap_inplace(d, 1, s);
      }
    }
    out.write(blk.data(), blk.size());
  }
  out.write(evlrs.data(), evlrs.size());
  out.commit();
}

}  // namespace simfilter::io
