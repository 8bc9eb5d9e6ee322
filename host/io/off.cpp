// off.cpp: OFF meshes: vertices read as the cloud, faces kept and written back.
#include <algorithm>

#include "io/formats.hpp"

namespace simfilter::io {

namespace {
/// Next line that is not blank or a comment, with any '#' comment cut off.
bool content_line(LineCursor& lc, std::string_view& line) {
  while (lc.next(line)) {
    const std::size_t h = line.find('#');
    if (h != std::string_view::npos) line = line.substr(0, h);
    Tokenizer t(line);
    std::string_view tok;
    if (t.next(tok)) return true;
  }
  return false;
}
}  // namespace

PointCloud read_off(const FileBuffer& f) {
  const char* b = f.chars();
  LineCursor lc(b, b + f.size());
  std::string_view line;
  if (!content_line(lc, line)) fail(f.path, at_byte(0) + ": empty file, expected 'OFF'");
  auto toks = split_ws(line);
  auto ex = std::make_shared<OffExtras>();
  const std::string kw(toks[0]);
  if (kw != "OFF" && kw != "COFF" && kw != "NOFF" && kw != "NCOFF" && kw != "CNOFF")
    fail(f.path, at_line(lc.line()) + ": not an OFF file (expected 'OFF', found '" +
                     kw.substr(0, 20) + "')");
  ex->keyword = kw;
  std::vector<std::string_view> counts(toks.begin() + 1, toks.end());
  if (counts.empty()) {
    if (!content_line(lc, line))
      fail(f.path, at_line(lc.line()) + ": missing the vertex/face counts");
    counts = split_ws(line);
  }
  std::uint64_t nv = 0, nf = 0;
  if (counts.size() < 2 || !parse_int(counts[0], nv) || !parse_int(counts[1], nf) ||
      (counts.size() > 2 && !parse_int(counts[2], ex->edges)))
    fail(f.path, at_line(lc.line()) + ": expected '<vertices> <faces> <edges>' counts");
  // Each vertex needs at least "x y z\n" (6 bytes), each face "1 0\n" (4 bytes).
  const std::size_t left = f.size() - lc.consumed();
  if (nv > left / 6 || nf > (left - nv * 6) / 4 + 1)
    fail(f.path, at_line(lc.line()) + ": counts of " + std::to_string(nv) + " vertices and " +
                     std::to_string(nf) + " faces do not fit in the " + std::to_string(left) +
                     " bytes that follow (truncated file or wrong count)");
  const std::size_t n = static_cast<std::size_t>(nv);
  std::vector<double> pos[3];
  for (auto& v : pos) v.resize(n);
  std::vector<std::vector<double>> extra;
  for (std::size_t i = 0; i < n; ++i) {
    if (!content_line(lc, line))
      fail(f.path, at_line(lc.line()) + ": file ends after " + std::to_string(i) + " of " +
                       std::to_string(n) + " vertices");
    Tokenizer tk(line);
    std::string_view tok;
    std::size_t k = 0;
    while (tk.next(tok)) {
      double v;
      if (!parse_double(tok, v))
        fail(f.path, at_line(lc.line()) + ": '" + std::string(tok.substr(0, 40)) +
                         "' is not a number (vertex " + std::to_string(i) + ")");
      if (k < 3) {
        pos[k][i] = v;
      } else {
        if (i == 0)
          extra.emplace_back(n, 0.0);
        else if (k - 3 >= extra.size())
          fail(f.path, at_line(lc.line()) + ": vertex " + std::to_string(i) +
                           " has more values than the first vertex");
        extra[k - 3][i] = v;
      }
      ++k;
    }
    if (k < 3 || (k - 3) != extra.size())
      fail(f.path, at_line(lc.line()) + ": vertex " + std::to_string(i) + " has " +
                       std::to_string(k) + " values, expected " + std::to_string(3 + extra.size()));
  }
  ex->face_start.reserve(static_cast<std::size_t>(nf) + 1);
  ex->face_start.push_back(0);
  ex->face_rest.reserve(static_cast<std::size_t>(nf));
  for (std::uint64_t fi = 0; fi < nf; ++fi) {
    if (!content_line(lc, line))
      fail(f.path, at_line(lc.line()) + ": file ends after " + std::to_string(fi) + " of " +
                       std::to_string(nf) + " faces");
    Tokenizer tk(line);
    std::string_view tok;
    std::uint32_t m = 0;
    if (!tk.next(tok) || !parse_int(tok, m))
      fail(f.path, at_line(lc.line()) + ": expected a face vertex count, found '" +
                       std::string(tok.substr(0, 40)) + "'");
    for (std::uint32_t j = 0; j < m; ++j) {
      std::int64_t idx;
      if (!tk.next(tok) || !parse_int(tok, idx))
        fail(f.path, at_line(lc.line()) + ": face " + std::to_string(fi) + " needs " +
                         std::to_string(m) + " vertex indices");
      if (idx < 0 || static_cast<std::uint64_t>(idx) >= nv)
        fail(f.path, at_line(lc.line()) + ": face " + std::to_string(fi) + " has vertex index " +
                         std::to_string(idx) + " out of range (" + std::to_string(nv) +
                         " vertices)");
      ex->face_index.push_back(idx);
    }
    ex->face_start.push_back(static_cast<std::uint32_t>(ex->face_index.size()));
    ex->face_rest.emplace_back(tk.rest());
  }
  PointCloud c;
  const bool normals = kw.find('N') != std::string::npos && kw != "OFF";
  for (std::size_t k = 0; k < extra.size(); ++k) {
    std::string name;
    if (normals && k < 3)
      name = std::string("n") + "xyz"[k];
    else if (kw.find('C') != std::string::npos && k - (normals ? 3 : 0) < 4)
      name = std::string(k - (normals ? 3 : 0) == 0   ? "red"
                         : k - (normals ? 3 : 0) == 1 ? "green"
                         : k - (normals ? 3 : 0) == 2 ? "blue"
                                                      : "alpha");
    else
      name = "col" + std::to_string(k + 3);
    c.attributes.push_back(float64_attribute(std::move(name), extra[k]));
  }
  set_positions(c, std::move(pos[0]), std::move(pos[1]), std::move(pos[2]));
  c.meta.format = Format::Off;
  c.meta.encoding = "ascii";
  c.meta.extras = ex;
  return c;
}

void write_off(const std::string& path, const PointCloud& c, WriteReport& rep) {
  const auto* ex = dynamic_cast<const OffExtras*>(c.meta.extras.get());
  // Faces: the OFF file's own (with any per-face text), or another mesh's (PLY, OBJ).
  std::vector<std::uint32_t> start;
  std::vector<std::int64_t> index;
  const std::vector<std::string>* rest = ex ? &ex->face_rest : nullptr;
  mesh_faces(c, start, index);  // none: start is {0}
  if (start.size() <= 1 || !ex) report_foreign_extras(c, Format::Off, rep);
  // The per-vertex values OFF can hold, in Geomview's vertex order after x y z: a normal
  // (N), then a colour (C: red green blue, alpha if there). Columns an OFF file had that are
  // neither (read as colK) go back after them; anything else cannot be named in OFF.
  std::vector<const Attribute*> cols;
  auto take = [&](std::initializer_list<const char*> names) {
    std::vector<const Attribute*> got;
    for (const char* nm : names) got.push_back(c.find(nm));
    for (const Attribute* a : got)
      if (!a) return false;
    cols.insert(cols.end(), got.begin(), got.end());
    return true;
  };
  const bool has_n = take({"nx", "ny", "nz"});
  const bool has_c = take({"red", "green", "blue"});
  if (has_c && c.find("alpha")) cols.push_back(c.find("alpha"));
  if (ex)
    for (const auto& a : c.attributes)
      if (a.name.size() > 3 && a.name.rfind("col", 0) == 0 &&
          a.name.find_first_not_of("0123456789", 3) == std::string::npos)
        cols.push_back(&a);
  std::string kw = std::string(has_c ? "C" : "") + (has_n ? "N" : "") + "OFF";
  // The input's own spelling (NCOFF and CNOFF both occur) when it says the same.
  if (ex && (ex->keyword.find('C') != std::string::npos) == has_c &&
      (ex->keyword.find('N') != std::string::npos) == has_n)
    kw = ex->keyword;
  std::string names;
  for (const auto& a : c.attributes)
    if (std::find(cols.begin(), cols.end(), &a) == cols.end())
      names += (names.empty() ? "" : ", ") + a.name;
  if (!names.empty())
    rep.dropped.push_back("per-point attributes (" + names +
                          "): OFF keeps positions, normals (nx ny nz) and colours (red green "
                          "blue alpha) only");
  std::vector<double> pos[3];
  output_coords(c, pos[0], pos[1], pos[2]);
  // Shortest double text: reads back as the same double (float text would not, as a double).
  const std::size_t nf = start.size() - 1;
  AtomicFile out(path);
  std::string buf = kw + "\n" + std::to_string(c.size()) + " " + std::to_string(nf) + " " +
                    std::to_string(ex ? ex->edges : 0) + "\n";
  for (std::size_t i = 0; i < c.size(); ++i) {
    for (int a = 0; a < 3; ++a) {
      if (a) buf += ' ';
      append_double(buf, pos[a][i]);
    }
    for (const Attribute* a : cols) {
      buf += ' ';
      append_scalar(buf, a->type, a->bytes.data() + i * scalar_size(a->type));
    }
    buf += '\n';
    out.flush_if_large(buf);
  }
  for (std::size_t k = 0; k < nf; ++k) {
    append_int(buf, start[k + 1] - start[k]);
    for (std::uint32_t j = start[k]; j < start[k + 1]; ++j) {
      buf += ' ';
      append_int(buf, index[j]);
    }
    if (rest && k < rest->size() && !(*rest)[k].empty()) {
      buf += ' ';
      buf += (*rest)[k];
    }
    buf += '\n';
    out.flush_if_large(buf);
  }
  out.write(buf);
  out.commit();
}

}  // namespace simfilter::io
