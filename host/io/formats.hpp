// formats.hpp: the per-format readers and writers behind read_cloud / write_cloud, and the
// FormatExtras each reader attaches to keep what is not per-point data.
#pragma once
#include <cstdint>
#include <simfilter/io.hpp>
#include <string>
#include <vector>

#include "io/io_util.hpp"

namespace simfilter::io {

// ---- PLY -------------------------------------------------------------------------------
struct PlyProperty {
  std::string name;
  ScalarType type = ScalarType::Float32;
  bool is_list = false;
  ScalarType count_type = ScalarType::UInt8;  ///< list length type
};

/// An element other than the vertex, its values packed record after record in native byte
/// order (a list: its count in count_type, then its items).
struct PlyElement {
  std::string name;
  std::uint64_t count = 0;
  std::vector<PlyProperty> props;
  std::vector<std::uint8_t> data;
};

struct PlyExtras : FormatExtras {
  Format format() const override { return Format::Ply; }
  /// Header lines other than format/element/property, in order ("comment ...", "obj_info ...").
  std::vector<std::string> header_lines;
  std::vector<PlyElement> elements;       ///< every element; the vertex entry has no data
  std::size_t vertex_index = 0;           ///< position of the vertex element in `elements`
  std::vector<PlyProperty> vertex_props;  ///< vertex properties as in the file (x, y, z included)
};

PointCloud read_ply(const FileBuffer& f);
void write_ply(const std::string& path, const PointCloud& c, const std::string& encoding,
               WriteReport& rep);

// ---- XYZ text --------------------------------------------------------------------------
struct XyzExtras : FormatExtras {
  Format format() const override { return Format::Xyz; }
  std::vector<std::string> columns;  ///< names of every column, in order (x, y, z included)
  bool header = false;               ///< the file had a line of column names
  bool count_line = false;           ///< the file started with the point count (.pts)
  char separator = ' ';
};

PointCloud read_xyz(const FileBuffer& f);
void write_xyz(const std::string& path, const PointCloud& c, WriteReport& rep);

// ---- OFF -------------------------------------------------------------------------------
struct OffExtras : FormatExtras {
  Format format() const override { return Format::Off; }
  std::string keyword = "OFF";
  std::vector<std::uint32_t> face_start;  ///< size faces + 1, offsets into face_index
  std::vector<std::int64_t> face_index;
  std::vector<std::string> face_rest;  ///< per face: text after the indices (colour), may be empty
  std::uint64_t edges = 0;
};

PointCloud read_off(const FileBuffer& f);
void write_off(const std::string& path, const PointCloud& c, WriteReport& rep);

// ---- OBJ -------------------------------------------------------------------------------
struct ObjExtras : FormatExtras {
  Format format() const override { return Format::Obj; }
  /// Every line that is not a vertex ("v") or, when there is one per vertex, a vertex normal
  /// ("vn"), in order, each ending in '\n': faces, groups, materials, comments.
  std::string other;
  /// The vertex and normal lines in file order: (offset in `other` where the line stood) << 1,
  /// | 1 for a normal. Faces index vertices by position, so the order is what keeps them valid.
  std::vector<std::uint64_t> slots;
  /// Comments after a vertex or normal line's values ("v 1 2 3  # scan 4"), in slot order:
  /// (index into slots, the text from the blanks before '#' to the line's end), written back
  /// after the line's new values.
  std::vector<std::pair<std::size_t, std::string>> trailing;
  std::size_t vertex_values = 3;  ///< numbers per "v" line (3; 4: w; 6: red green blue)
  bool vertex_normals = false;    ///< "vn" lines, one per vertex, read as nx ny nz
  /// The "f" lines' vertex indices, 0-based, to carry the faces to PLY and OFF: size faces + 1,
  /// offsets into face_index (the lines themselves stay in `other`).
  std::vector<std::uint32_t> face_start;
  std::vector<std::int64_t> face_index;
  std::size_t faces() const { return face_start.empty() ? 0 : face_start.size() - 1; }
};

PointCloud read_obj(const FileBuffer& f);
void write_obj(const std::string& path, const PointCloud& c, WriteReport& rep);

// ---- PCD -------------------------------------------------------------------------------
struct PcdField {
  std::string name;
  char type = 'F';  ///< F, I or U
  int size = 4;
  int count = 1;
};

struct PcdExtras : FormatExtras {
  Format format() const override { return Format::Pcd; }
  std::string version = "0.7";
  std::vector<PcdField> fields;
  std::uint64_t width = 0, height = 1;
  std::string viewpoint = "0 0 0 1 0 0 0";
};

PointCloud read_pcd(const FileBuffer& f);
void write_pcd(const std::string& path, const PointCloud& c, const std::string& encoding,
               WriteReport& rep);

/// LZF (liblzf format), as PCD's binary_compressed uses it.
std::vector<std::uint8_t> lzf_compress(const std::uint8_t* in, std::size_t n);
/// Decompress exactly `out_size` bytes; false if the stream is malformed or sizes disagree.
bool lzf_decompress(const std::uint8_t* in, std::size_t n, std::uint8_t* out, std::size_t out_size,
                    std::string* why = nullptr);

// ---- LAS -------------------------------------------------------------------------------
struct LasExtras : FormatExtras {
  Format format() const override { return Format::Las; }
  std::vector<std::uint8_t> header;  ///< the public header block as read
  std::vector<std::uint8_t> vlrs;    ///< bytes between the header and the point data
  std::vector<std::uint8_t> evlrs;   ///< bytes after the point data (EVLRs, waveforms)
  int point_format = 0;
  int record_length = 20;
  int version_minor = 2;
  double scale[3] = {0.001, 0.001, 0.001};
  double offset[3] = {0.0, 0.0, 0.0};
  std::uint64_t points = 0;
  std::vector<std::string> extra_names;  ///< attributes holding the extra bytes, in order
  std::vector<ScalarType> extra_types;   ///< their types in the file
};

PointCloud read_las(const FileBuffer& f);
void write_las(const std::string& path, const PointCloud& c, WriteReport& rep);

// ---- shared ----------------------------------------------------------------------------
/// The polygon faces a cloud read from a mesh carries (OFF faces, OBJ "f" lines, a PLY "face"
/// element of one vertex-index list): start has size faces + 1, offsets into index (0-based
/// vertex indices). False when it has none.
bool mesh_faces(const PointCloud& c, std::vector<std::uint32_t>& start,
                std::vector<std::int64_t>& index);

/// One line for WriteReport.dropped for extras of another format that the target cannot hold.
void report_foreign_extras(const PointCloud& c, Format target, WriteReport& rep);

}  // namespace simfilter::io
