// xyz.cpp: text point lists (.xyz .txt .pts .csv): whitespace or comma separated, three or
// more numeric columns, extra columns kept as attributes.
#include <algorithm>
#include <filesystem>

#include "io/formats.hpp"

namespace simfilter::io {

namespace {
bool is_comment(std::string_view l) {
  std::size_t i = 0;
  while (i < l.size() && (l[i] == ' ' || l[i] == '\t')) ++i;
  return i >= l.size() || l[i] == '#' || (l[i] == '/' && i + 1 < l.size() && l[i + 1] == '/');
}

std::string unquote(std::string_view t) {
  if (t.size() >= 2 && (t.front() == '"' || t.front() == '\'') && t.back() == t.front())
    t = t.substr(1, t.size() - 2);
  return std::string(t);
}

/// Default names of the columns after x y z (six columns: the usual x y z nx ny nz).
std::string column_name(std::size_t k, std::size_t ncols) {
  if (ncols == 6 && k >= 3) return std::string("n") + "xyz"[k - 3];
  return "col" + std::to_string(k);
}
}  // namespace

PointCloud read_xyz(const FileBuffer& f) {
  const char* b = f.chars();
  LineCursor lc(b, b + f.size());
  std::string_view line;
  auto ex = std::make_shared<XyzExtras>();
  PointCloud c;
  std::vector<std::string> comments;
  std::size_t ncols = 0;
  bool comma = false;
  std::vector<std::vector<double>> cols;
  std::vector<double> tmp;
  bool first = true;
  while (lc.next(line)) {
    if (is_comment(line)) {
      std::size_t i = 0;
      while (i < line.size() &&
             (line[i] == ' ' || line[i] == '\t' || line[i] == '#' || line[i] == '/'))
        ++i;
      if (i < line.size()) comments.emplace_back(line.substr(i));
      continue;
    }
    if (first) {
      first = false;
      comma = line.find(',') != std::string_view::npos;
      ex->separator = comma ? ',' : ' ';
      Tokenizer tk(line, comma);
      std::vector<std::string_view> toks;
      std::string_view t;
      while (tk.next(t)) toks.push_back(t);
      std::uint64_t cnt;
      if (toks.size() == 1 && parse_int(toks[0], cnt)) {  // .pts: the point count first
        ex->count_line = true;
        first = true;
        continue;
      }
      bool numeric = true;
      double d;
      for (auto tok : toks) numeric = numeric && parse_double(tok, d);
      if (!numeric) {
        if (ex->header)
          fail(f.path,
               at_line(lc.line()) + ": not a number in '" + std::string(line.substr(0, 60)) + "'");
        if (toks.size() < 3)
          fail(f.path, at_line(lc.line()) +
                           ": expected at least 3 numeric columns (x y z), found '" +
                           std::string(line.substr(0, 60)) + "'");
        bool header = true;  // a line of names: no token is a number
        for (auto tok : toks) header = header && !parse_double(tok, d);
        if (!header)
          fail(f.path,
               at_line(lc.line()) + ": not a number in '" + std::string(line.substr(0, 60)) + "'");
        ex->header = true;
        for (auto tok : toks) ex->columns.push_back(unquote(tok));
        ncols = toks.size();
        first = true;  // the next line sets the columns up
        continue;
      }
      if (toks.size() < 3)
        fail(f.path, at_line(lc.line()) + ": expected at least 3 numeric columns (x y z), found " +
                         std::to_string(toks.size()));
      if (ex->header && toks.size() != ncols)
        fail(f.path, at_line(lc.line()) + ": expected " + std::to_string(ncols) +
                         " columns as named in the header, found " + std::to_string(toks.size()));
      ncols = toks.size();
      cols.resize(ncols);
      // Estimate the row count from this line's length; only a hint for reserve().
      const std::size_t est = f.size() / (line.size() + 1) + 16;
      for (auto& col : cols) col.reserve(std::min(est, f.size() / (2 * ncols) + 1));
    }
    Tokenizer tk(line, comma);
    std::string_view tok;
    std::size_t k = 0;
    for (; k < ncols && tk.next(tok); ++k) {
      double v;
      if (!parse_double(tok, v))
        fail(f.path, at_line(lc.line()) + ", column " + std::to_string(k + 1) + ": '" +
                         std::string(tok.substr(0, 40)) + "' is not a number");
      cols[k].push_back(v);
    }
    if (k < ncols || tk.next(tok)) {
      std::size_t found = k;
      while (tk.next(tok)) ++found;
      if (k == ncols) ++found;
      fail(f.path, at_line(lc.line()) + ": expected " + std::to_string(ncols) + " columns, found " +
                       std::to_string(found));
    }
  }
  if (cols.empty()) {
    if (!ex->header && !ex->count_line && first && comments.empty() && f.size() == 0)
      fail(f.path, "empty file (no points)");
    cols.resize(std::max<std::size_t>(ncols, 3));
    ncols = cols.size();
  }
  if (!ex->header) {
    ex->columns = {"x", "y", "z"};
    for (std::size_t k = 3; k < ncols; ++k) ex->columns.push_back(column_name(k, ncols));
  }
  for (std::size_t k = 3; k < ncols; ++k) {
    for (const auto& o : c.attributes)
      if (o.name == ex->columns[k])
        fail(f.path, "column '" + o.name + "' named twice in the header");
    c.attributes.push_back(float64_attribute(ex->columns[k], cols[k]));
    std::vector<double>().swap(cols[k]);
  }
  set_positions(c, std::move(cols[0]), std::move(cols[1]), std::move(cols[2]));
  c.meta.format = Format::Xyz;
  c.meta.encoding = "ascii";
  c.meta.comments = std::move(comments);
  c.meta.extras = ex;
  return c;
}

void write_xyz(const std::string& path, const PointCloud& c, WriteReport& rep) {
  const auto* ex = dynamic_cast<const XyzExtras*>(c.meta.extras.get());
  std::string ext = std::filesystem::path(path).extension().string();
  for (char& ch : ext) ch = static_cast<char>(ch >= 'A' && ch <= 'Z' ? ch + 32 : ch);
  const bool csv = ext == ".csv";
  const char sep = csv ? ',' : (ex ? ex->separator : ' ');
  // Names other than the defaults the reader would give need a line of column names.
  bool custom = false;
  for (std::size_t k = 0; k < c.attributes.size(); ++k)
    custom = custom || c.attributes[k].name != column_name(k + 3, c.attributes.size() + 3);
  // An empty cloud still gets its column names, so the file reads back (as 0 points).
  const bool header = csv || (ex && ex->header) || custom || c.size() == 0;
  const bool count_line = ext == ".pts" || (ex && ex->count_line && !csv);
  report_foreign_extras(c, Format::Xyz, rep);

  std::vector<double> pos[3];
  output_coords(c, pos[0], pos[1], pos[2]);
  // Shortest double text: reads back as the same double (float text would not, as a double).
  AtomicFile out(path);
  std::string buf;
  if (count_line) buf += std::to_string(c.size()) + "\n";
  for (const auto& cm : c.meta.comments) {
    std::string one = cm;
    std::replace(one.begin(), one.end(), '\n', ' ');
    buf += "# " + one + "\n";
  }
  if (header) {
    buf += "x";
    buf += sep;
    buf += "y";
    buf += sep;
    buf += "z";
    for (const auto& a : c.attributes) {
      buf += sep;
      std::string nm = a.name;
      std::replace(nm.begin(), nm.end(), sep, '_');
      std::replace(nm.begin(), nm.end(), ' ', '_');
      buf += nm;
    }
    buf += '\n';
  }
  for (std::size_t i = 0; i < c.size(); ++i) {
    for (int a = 0; a < 3; ++a) {
      if (a) buf += sep;
      append_double(buf, pos[a][i]);
    }
    for (const auto& at : c.attributes) {
      buf += sep;
      // Text columns read back as float64: print float32 values as the doubles they are.
      if (at.type == ScalarType::Float32)
        append_double(buf, at.get(i));
      else
        append_scalar(buf, at.type, at.bytes.data() + i * scalar_size(at.type));
    }
    buf += '\n';
    out.flush_if_large(buf);
  }
  out.write(buf);
  out.commit();
}

}  // namespace simfilter::io
