// obj.cpp: Wavefront OBJ: vertices read as the cloud, every other line kept and written back.
#include <algorithm>

#include "io/formats.hpp"

namespace simfilter::io {

namespace {

/// The line's keyword ("v", "vn", "f", "#..."), empty for a blank line.
std::string_view keyword(std::string_view line) {
  Tokenizer t(line);
  std::string_view tok;
  return t.next(tok) ? tok : std::string_view();
}

/// Names of the values after x y z on a v line: w (a rational curve's weight), or a colour
/// (red green blue, as MeshLab and others write it), or col3... when neither.
std::vector<std::string> vertex_columns(std::size_t values) {
  std::vector<std::string> names;
  if (values == 4) return {"w"};
  for (std::size_t k = 3; k < values; ++k)
    names.push_back(values >= 6 && k < 6 ? std::string(k == 3   ? "red"
                                                       : k == 4 ? "green"
                                                                : "blue")
                                         : "col" + std::to_string(k));
  return names;
}

}  // namespace

PointCloud read_obj(const FileBuffer& f) {
  const char* b = f.chars();
  if (f.size() == 0) fail(f.path, at_byte(0) + ": empty file (no vertices)");
  // First pass: how many v and vn lines. Normals are the vertices' own when there is one per
  // vertex (MeshLab writes "vn" before each "v"); otherwise faces index them and they stay text.
  // A face corner v/vt/vn naming another normal than its vertex's means the normals are shared
  // by index, whatever their count.
  std::size_t nv = 0, nn = 0;
  bool other_normal = false;
  {
    LineCursor lc(b, b + f.size());
    std::string_view line;
    while (lc.next(line)) {
      const std::string_view kw = keyword(line);
      nv += kw == "v";
      nn += kw == "vn";
      if (kw != "f" || other_normal) continue;
      Tokenizer tk(line.substr(0, line.find('#')));
      std::string_view tok;
      tk.next(tok);
      while (tk.next(tok)) {
        const std::size_t s1 = tok.find('/'), s2 = tok.find('/', s1 + (s1 != tok.npos));
        std::int64_t iv = 0, in = 0;
        if (s1 == tok.npos || s2 == tok.npos || !parse_int(tok.substr(0, s1), iv) ||
            !parse_int(tok.substr(s2 + 1), in))
          continue;  // no normal named, or malformed (the second pass says so)
        const std::int64_t av = iv > 0 ? iv : static_cast<std::int64_t>(nv) + iv + 1;
        const std::int64_t an = in > 0 ? in : static_cast<std::int64_t>(nn) + in + 1;
        other_normal = other_normal || av != an;
      }
    }
  }
  const bool vertex_normals = nn > 0 && nn == nv && !other_normal;
  auto ex = std::make_shared<ObjExtras>();
  ex->vertex_normals = vertex_normals;
  ex->face_start.push_back(0);
  ex->slots.reserve(nv + (vertex_normals ? nn : 0));
  std::vector<double> pos[3];
  for (auto& v : pos) v.reserve(nv);
  std::vector<std::vector<double>> extra;
  std::vector<double> nrm[3];
  if (vertex_normals)
    for (auto& v : nrm) v.reserve(nn);
  LineCursor lc(b, b + f.size());
  std::string_view line;
  std::size_t values = 0;  // numbers on the first v line; every v line must have as many
  while (lc.next(line)) {
    const std::string_view kw = keyword(line);
    const bool is_v = kw == "v", is_vn = vertex_normals && kw == "vn";
    if (!is_v && !is_vn) {
      if (kw == "f") {
        // Vertex indices (the first of v/vt/vn), 1-based or negative (relative to the vertices
        // read so far), kept 0-based for the formats faces can be carried to.
        Tokenizer tk(line.substr(0, line.find('#')));
        std::string_view tok;
        tk.next(tok);
        const std::size_t before = ex->face_index.size();
        while (tk.next(tok)) {
          std::int64_t idx = 0;
          const std::string_view first = tok.substr(0, tok.find('/'));
          if (!parse_int(first, idx) || idx == 0)
            fail(f.path, at_line(lc.line()) + ": face vertex '" + std::string(tok.substr(0, 40)) +
                             "' is not a vertex index (1-based, or negative to count back)");
          const std::int64_t at =
              idx > 0 ? idx - 1 : static_cast<std::int64_t>(pos[0].size()) + idx;
          if (at < 0 || at >= static_cast<std::int64_t>(nv))
            fail(f.path, at_line(lc.line()) + ": face vertex index " + std::to_string(idx) +
                             " out of range (" +
                             (idx > 0 ? std::to_string(nv) + " vertices in the file"
                                      : std::to_string(pos[0].size()) + " vertices before it") +
                             ")");
          ex->face_index.push_back(at);
        }
        if (ex->face_index.size() == before)
          fail(f.path, at_line(lc.line()) + ": face with no vertices");
        ex->face_start.push_back(static_cast<std::uint32_t>(ex->face_index.size()));
      }
      ex->other.append(line.data(), line.size());
      ex->other += '\n';
      continue;
    }
    ex->slots.push_back((static_cast<std::uint64_t>(ex->other.size()) << 1) | (is_vn ? 1u : 0u));
    const std::size_t hash = line.find('#');  // a comment after the values, kept for OBJ
    if (hash != std::string_view::npos) {
      std::size_t from = hash;
      while (from > 0 && (line[from - 1] == ' ' || line[from - 1] == '\t')) --from;
      ex->trailing.emplace_back(ex->slots.size() - 1, std::string(line.substr(from)));
    }
    Tokenizer tk(hash == std::string_view::npos ? line : line.substr(0, hash));
    std::string_view tok;
    tk.next(tok);  // the keyword
    const std::size_t i = is_v ? pos[0].size() : nrm[0].size();
    const char* what = is_v ? "vertex " : "vertex normal ";
    std::size_t k = 0;
    while (tk.next(tok)) {
      double v;
      if (!parse_double(tok, v))
        fail(f.path, at_line(lc.line()) + ": '" + std::string(tok.substr(0, 40)) +
                         "' is not a number (" + what + std::to_string(i) + ")");
      if (is_vn) {
        if (k < 3) nrm[k].push_back(v);
      } else if (k < 3) {
        pos[k].push_back(v);
      } else {
        if (i == 0)
          extra.emplace_back().reserve(nv);
        else if (k - 3 >= extra.size())
          fail(f.path, at_line(lc.line()) + ": vertex " + std::to_string(i) + " has more values (" +
                           std::to_string(k + 1) + ") than the first vertex (" +
                           std::to_string(values) + ")");
        extra[k - 3].push_back(v);
      }
      ++k;
    }
    if (is_vn) {
      if (k != 3)
        fail(f.path, at_line(lc.line()) + ": vertex normal " + std::to_string(i) + " has " +
                         std::to_string(k) + " values, expected 3");
      continue;
    }
    if (i == 0) values = k;
    if (k < 3 || k != values)
      fail(f.path, at_line(lc.line()) + ": vertex " + std::to_string(i) + " has " +
                       std::to_string(k) + " values, expected " +
                       (i == 0 ? std::string("x y z and optional w or colour")
                               : std::to_string(values) + " as the first vertex"));
  }
  if (nv == 0 && ex->other.find_first_not_of(" \t\r\n") == std::string::npos)
    fail(f.path, at_byte(0) + ": no vertices ('v' lines)");
  ex->vertex_values = std::max<std::size_t>(values, 3);
  PointCloud c;
  const std::vector<std::string> names = vertex_columns(ex->vertex_values);
  for (std::size_t k = 0; k < extra.size(); ++k)
    c.attributes.push_back(float64_attribute(names[k], extra[k]));
  if (vertex_normals)
    for (int a = 0; a < 3; ++a)
      c.attributes.push_back(float64_attribute(std::string("n") + "xyz"[a], nrm[a]));
  set_positions(c, std::move(pos[0]), std::move(pos[1]), std::move(pos[2]));
  c.meta.format = Format::Obj;
  c.meta.encoding = "ascii";
  c.meta.extras = ex;
  return c;
}

void write_obj(const std::string& path, const PointCloud& c, WriteReport& rep) {
  const auto* ex = dynamic_cast<const ObjExtras*>(c.meta.extras.get());
  std::size_t ex_vertices = 0;
  if (ex)
    for (const std::uint64_t s : ex->slots) ex_vertices += (s & 1u) ? 0 : 1;
  // The file's own lines come back only when they still describe these vertices (faces index
  // them by position, so the same count in the same order).
  const bool own = ex && ex_vertices == c.size();
  if (!own) report_foreign_extras(c, Format::Obj, rep);
  // Values after x y z: the columns an OBJ file had, else a colour (red green blue).
  std::vector<const Attribute*> cols;
  if (own) {
    for (const std::string& nm : vertex_columns(ex->vertex_values))
      if (const Attribute* a = c.find(nm)) cols.push_back(a);
    if (cols.size() != ex->vertex_values - 3) cols.clear();  // some were removed: x y z only
  }
  if (cols.empty() && c.find("red") && c.find("green") && c.find("blue"))
    cols = {c.find("red"), c.find("green"), c.find("blue")};
  const Attribute* n[3] = {c.find("nx"), c.find("ny"), c.find("nz")};
  // Normals go on "vn" lines: one per vertex in a new file, or where the OBJ had its own; an
  // OBJ whose faces index shared normals keeps those lines as they were.
  const bool normals = n[0] && n[1] && n[2] && (!own || ex->vertex_normals);
  if (own && ex->vertex_normals && !normals)
    rep.dropped.push_back("the vertex normals ('vn' lines): the cloud has no nx ny nz");
  std::string names;
  for (const auto& a : c.attributes)
    if (std::find(cols.begin(), cols.end(), &a) == cols.end() &&
        !(normals && (&a == n[0] || &a == n[1] || &a == n[2])))
      names += (names.empty() ? "" : ", ") + a.name;
  if (!names.empty())
    rep.dropped.push_back("per-point attributes (" + names +
                          "): OBJ vertices keep positions, a colour (red green blue) and normals "
                          "(nx ny nz) only");
  std::vector<double> pos[3];
  output_coords(c, pos[0], pos[1], pos[2]);
  std::string buf;
  auto vertex = [&](std::size_t i) {
    buf += 'v';
    for (int a = 0; a < 3; ++a) {
      buf += ' ';
      append_double(buf, pos[a][i]);
    }
    for (const Attribute* a : cols) {
      buf += ' ';
      // OBJ colours are 0..1: 8- and 16-bit channels (a PLY's, a LAS's, the similarity
      // colouring's) are scaled to it; any other type is written as it is.
      if (a->type == ScalarType::UInt8 || a->type == ScalarType::UInt16)
        append_double(buf, a->get(i) / (a->type == ScalarType::UInt8 ? 255.0 : 65535.0));
      else
        append_scalar(buf, a->type, a->bytes.data() + i * scalar_size(a->type));
    }
    buf += '\n';
  };
  auto normal = [&](std::size_t i) {
    buf += "vn";
    for (const Attribute* a : n) {
      buf += ' ';
      append_scalar(buf, a->type, a->bytes.data() + i * scalar_size(a->type));
    }
    buf += '\n';
  };
  AtomicFile out(path);
  if (own) {
    // The other lines in order, each vertex (and its normal, when they were per vertex) back
    // where it stood.
    std::size_t from = 0, vi = 0, ni = 0;
    auto comment = ex->trailing.begin();
    for (std::size_t k = 0; k < ex->slots.size(); ++k) {
      const std::uint64_t s = ex->slots[k];
      const std::size_t at = static_cast<std::size_t>(s >> 1);
      buf.append(ex->other, from, at - from);
      from = at;
      const bool written = !(s & 1u) || normals;
      if (s & 1u) {
        if (normals) normal(ni);
        ++ni;
      } else {
        vertex(vi++);
      }
      if (comment != ex->trailing.end() && comment->first == k) {
        if (written) {  // back before the line end the lambda wrote
          buf.pop_back();
          buf += comment->second;
          buf += '\n';
        }
        ++comment;
      }
      out.flush_if_large(buf);
    }
    buf.append(ex->other, from, std::string::npos);
  } else {
    std::vector<std::uint32_t> start;
    std::vector<std::int64_t> index;
    mesh_faces(c, start, index);  // another mesh's (OFF, PLY); none: start is {0}
    buf = "# OBJ written by simfilter: " + std::to_string(c.size()) + " vertices, " +
          std::to_string(start.size() - 1) + " faces\n";
    for (std::size_t i = 0; i < c.size(); ++i) {
      if (normals) normal(i);
      vertex(i);
      out.flush_if_large(buf);
    }
    for (std::size_t k = 0; k + 1 < start.size(); ++k) {  // 1-based indices
      buf += 'f';
      for (std::uint32_t j = start[k]; j < start[k + 1]; ++j) {
        buf += ' ';
        append_int(buf, index[j] + 1);
      }
      buf += '\n';
      out.flush_if_large(buf);
    }
  }
  out.write(buf);
  out.commit();
}

}  // namespace simfilter::io
