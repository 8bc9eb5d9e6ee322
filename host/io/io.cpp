// io.cpp: read_cloud / write_cloud: format choice, input protection, dispatch to the formats.
#include <algorithm>
#include <filesystem>
#include <simfilter/io.hpp>

#include "io/formats.hpp"

namespace simfilter {

namespace fs = std::filesystem;

namespace {
std::string lower_ext(const std::string& path) {
  std::string e = fs::path(path).extension().string();
  for (char& ch : e) ch = static_cast<char>(ch >= 'A' && ch <= 'Z' ? ch + 32 : ch);
  return e;
}

const char* kLazHelp =
    "compressed LAS (LAZ) is not supported yet; decompress it first, e.g. "
    "`laszip -i in.laz -o out.las` or `pdal translate in.laz out.las`";

/// Guess the format from the first bytes, for files with an unknown extension.
Format sniff(const io::FileBuffer& f) {
  const std::string head(f.chars(), std::min<std::size_t>(f.size(), 64));
  if (head.rfind("ply", 0) == 0 && head.size() > 3 && (head[3] == '\n' || head[3] == '\r'))
    return Format::Ply;
  if (head.rfind("LASF", 0) == 0) return Format::Las;
  if (head.rfind("# .PCD", 0) == 0 || head.rfind("VERSION", 0) == 0) return Format::Pcd;
  if (head.rfind("OFF", 0) == 0 || head.rfind("COFF", 0) == 0 || head.rfind("NOFF", 0) == 0)
    return Format::Off;
  return Format::Unknown;
}
}  // namespace

Format format_from_extension(const std::string& path) {
  const std::string e = lower_ext(path);
  if (e == ".ply") return Format::Ply;
  if (e == ".xyz" || e == ".txt" || e == ".pts" || e == ".csv" || e == ".asc") return Format::Xyz;
  if (e == ".pcd") return Format::Pcd;
  if (e == ".las") return Format::Las;
  if (e == ".off") return Format::Off;
  if (e == ".obj") return Format::Obj;
  return Format::Unknown;
}

Format format_from_name(const std::string& name) {
  std::string n = name;
  for (char& ch : n) ch = static_cast<char>(ch >= 'A' && ch <= 'Z' ? ch + 32 : ch);
  if (n == "ply") return Format::Ply;
  if (n == "xyz" || n == "txt" || n == "pts" || n == "csv") return Format::Xyz;
  if (n == "pcd") return Format::Pcd;
  if (n == "las") return Format::Las;
  if (n == "off") return Format::Off;
  if (n == "obj") return Format::Obj;
  return Format::Unknown;
}

const char* format_name(Format f) {
  switch (f) {
    case Format::Ply:
      return "ply";
    case Format::Xyz:
      return "xyz";
    case Format::Pcd:
      return "pcd";
    case Format::Las:
      return "las";
    case Format::Off:
      return "off";
    case Format::Obj:
      return "obj";
    case Format::Unknown:
      break;
  }
  return "unknown";
}

PointCloud read_cloud(const std::string& path, const ReadOptions& opts) {
  const std::string ext = lower_ext(path);
  Format fmt = opts.format;
  if (fmt == Format::Unknown && ext == ".laz") throw IoError(path, kLazHelp);
  if (fmt == Format::Unknown) fmt = format_from_extension(path);
  io::FileBuffer f = io::read_file(path);
  if (fmt == Format::Unknown) fmt = sniff(f);
  if (fmt == Format::Unknown)
    throw IoError(path, "unknown file format (extension '" + ext +
                            "'); name it .ply/.xyz/.txt/.pts/.csv/.pcd/.las/.off/.obj or give the "
                            "format");
  switch (fmt) {
    case Format::Ply:
      return io::read_ply(f);
    case Format::Xyz:
      return io::read_xyz(f);
    case Format::Pcd:
      return io::read_pcd(f);
    case Format::Las:
      return io::read_las(f);
    case Format::Off:
      return io::read_off(f);
    case Format::Obj:
      return io::read_obj(f);
    case Format::Unknown:
      break;
  }
  throw IoError(path, "unknown file format");
}

namespace {
bool same_file(const std::string& a, const std::string& b) {
  std::error_code ec;
  if (fs::exists(a, ec) && fs::exists(b, ec)) return fs::equivalent(a, b, ec);
  return fs::weakly_canonical(a, ec) == fs::weakly_canonical(b, ec);
}
}  // namespace

WriteReport write_cloud(const std::string& path, const PointCloud& cloud,
                        const WriteOptions& opts) {
  if (!opts.input_path.empty() && !opts.in_place && same_file(path, opts.input_path))
    throw UsageError("output " + path +
                     " is the input file; refusing to overwrite it (use --in-place)");
  const std::string ext = lower_ext(path);
  Format fmt = opts.format;
  if (fmt == Format::Unknown && ext == ".laz")
    throw IoError(path, "writing compressed LAS (LAZ) is not supported; write .las");
  if (fmt == Format::Unknown) fmt = format_from_extension(path);
  if (fmt == Format::Unknown)
    throw UsageError(path + ": cannot tell the output format from extension '" + ext +
                     "'; use .ply/.xyz/.txt/.pts/.csv/.pcd/.las/.off/.obj or give the format");
  const std::size_t n = cloud.size();
  if (cloud.y.size() != n || cloud.z.size() != n) throw UsageError("cloud x, y, z sizes differ");
  for (const auto& a : cloud.attributes)
    if (a.count() != n || a.bytes.size() != n * scalar_size(a.type))
      throw UsageError("attribute '" + a.name + "' has " + std::to_string(a.count()) +
                       " values for " + std::to_string(n) + " points");
  // The encoding names belong to the cloud's own format; elsewhere use the target's default.
  std::string enc = opts.encoding;
  // XYZ and OFF are text only and LAS has no encodings to pick: a name given for them would be
  // ignored, so it is refused before anything is written.
  const bool text_only = fmt == Format::Xyz || fmt == Format::Off || fmt == Format::Obj;
  if (!enc.empty() && (fmt == Format::Las || (text_only && enc != "ascii")))
    throw UsageError(path + ": encoding '" + enc + "' does not apply to " + format_name(fmt) +
                     " output (" +
                     (text_only ? "it is text; leave the encoding empty or 'ascii'"
                                : "it has no encodings; leave the encoding empty") +
                     ")");
  WriteReport rep;
  switch (fmt) {
    case Format::Ply:
      io::write_ply(path, cloud, enc, rep);
      break;
    case Format::Xyz:
      io::write_xyz(path, cloud, rep);
      break;
    case Format::Pcd:
      io::write_pcd(path, cloud, enc, rep);
      break;
    case Format::Las:
      io::write_las(path, cloud, rep);
      break;
    case Format::Off:
      io::write_off(path, cloud, rep);
      break;
    case Format::Obj:
      io::write_obj(path, cloud, rep);
      break;
    case Format::Unknown:
      break;
  }
  return rep;
}

namespace io {

namespace {
/// A PLY element that holds polygon faces only: "face" with one list of vertex indices.
bool ply_faces(const PlyElement& e) {
  return e.name == "face" && e.props.size() == 1 && e.props[0].is_list;
}
}  // namespace

bool mesh_faces(const PointCloud& c, std::vector<std::uint32_t>& start,
                std::vector<std::int64_t>& index) {
  start.assign(1, 0);
  index.clear();
  const FormatExtras* e = c.meta.extras.get();
  if (const auto* o = dynamic_cast<const OffExtras*>(e)) {
    if (o->face_start.size() <= 1) return false;
    start = o->face_start;
    index = o->face_index;
  } else if (const auto* ob = dynamic_cast<const ObjExtras*>(e)) {
    if (ob->face_start.size() <= 1) return false;
    start = ob->face_start;
    index = ob->face_index;
  } else if (const auto* pe = dynamic_cast<const PlyExtras*>(e)) {
    for (const auto& el : pe->elements) {
      if (!ply_faces(el)) continue;
      const auto& p = el.props[0];
      const std::uint8_t* d = el.data.data();
      for (std::uint64_t r = 0; r < el.count; ++r) {
        const auto m = static_cast<std::size_t>(scalar_to_double(p.count_type, d));
        d += scalar_size(p.count_type);
        for (std::size_t j = 0; j < m; ++j, d += scalar_size(p.type))
          index.push_back(static_cast<std::int64_t>(scalar_to_double(p.type, d)));
        start.push_back(static_cast<std::uint32_t>(index.size()));
      }
    }
  }
  return start.size() > 1;
}

void report_foreign_extras(const PointCloud& c, Format target, WriteReport& rep) {
  const FormatExtras* e = c.meta.extras.get();
  if (!e || e->format() == target) return;
  // Polygon faces go to every mesh format (PLY, OFF, OBJ).
  const bool mesh = target == Format::Ply || target == Format::Off || target == Format::Obj;
  if (const auto* p = dynamic_cast<const PlyExtras*>(e)) {
    for (std::size_t i = 0; i < p->elements.size(); ++i)
      if (i != p->vertex_index && !(mesh && ply_faces(p->elements[i])))
        rep.dropped.push_back("PLY element '" + p->elements[i].name + "' (" +
                              std::to_string(p->elements[i].count) + " records)");
    std::size_t info = 0;
    for (const auto& l : p->header_lines) info += l.rfind("obj_info", 0) == 0 ? 1 : 0;
    if (info) rep.dropped.push_back(std::to_string(info) + " PLY obj_info header lines");
  } else if (const auto* o = dynamic_cast<const OffExtras*>(e)) {
    const std::size_t nf = o->face_start.empty() ? 0 : o->face_start.size() - 1;
    if (nf && !mesh) rep.dropped.push_back(std::to_string(nf) + " OFF faces");
  } else if (const auto* d = dynamic_cast<const PcdExtras*>(e)) {
    if (d->height > 1)
      rep.dropped.push_back("PCD organized layout (width " + std::to_string(d->width) +
                            " x height " + std::to_string(d->height) + ")");
    if (d->viewpoint != "0 0 0 1 0 0 0")
      rep.dropped.push_back("PCD viewpoint (" + d->viewpoint + ")");
  } else if (const auto* ob = dynamic_cast<const ObjExtras*>(e)) {
    if (ob->faces() && !mesh) rep.dropped.push_back(std::to_string(ob->faces()) + " OBJ faces");
    // Lines other than vertices, faces and blanks: comments, and texture coordinates, shared
    // normals, groups, materials, polylines.
    std::size_t comments = 0, lines = 0;
    for (std::size_t from = 0; from < ob->other.size();) {
      const std::size_t end = ob->other.find('\n', from);
      const std::string_view line(ob->other.data() + from, end - from);
      const std::size_t k = line.find_first_not_of(" \t");
      if (k != std::string_view::npos && line[k] == '#')
        ++comments;
      else if (k != std::string_view::npos &&
               !(line.substr(k, 2) == "f " || line.substr(k, 2) == "f\t"))
        ++lines;
      from = end + 1;
    }
    if (comments) rep.dropped.push_back(std::to_string(comments) + " OBJ comment lines");
    if (!ob->trailing.empty())
      rep.dropped.push_back(std::to_string(ob->trailing.size()) +
                            " OBJ comments after vertex values");
    if (lines)
      rep.dropped.push_back(std::to_string(lines) +
                            " OBJ lines besides vertices and faces (texture coordinates, shared "
                            "normals, groups, materials)");
  } else if (const auto* l = dynamic_cast<const LasExtras*>(e)) {
    rep.dropped.push_back("LAS header (scale, offset, system identifier, dates) and " +
                          std::to_string(l->vlrs.size() + l->evlrs.size()) +
                          " bytes of VLRs/EVLRs");
  }
  const bool keeps_comments =
      target == Format::Ply || target == Format::Pcd || target == Format::Xyz;
  if (!keeps_comments && !c.meta.comments.empty())
    rep.dropped.push_back(std::to_string(c.meta.comments.size()) + " header comments");
}

}  // namespace io
}  // namespace simfilter
