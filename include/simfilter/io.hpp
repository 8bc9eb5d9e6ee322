// simfilter/io.hpp: reading and writing point clouds (PLY, XYZ text, PCD, LAS, OFF, OBJ).
#pragma once
#include <string>
#include <vector>

#include "simfilter/cloud.hpp"

namespace simfilter {

struct ReadOptions {
  Format format = Format::Unknown;  ///< Unknown: choose from the file extension
};

struct WriteOptions {
  Format format = Format::Unknown;  ///< Unknown: choose from the file extension
  std::string encoding;             ///< empty: the cloud's own encoding if same format, else binary
                                    ///< (PLY, PCD); XYZ, OFF and OBJ take only "ascii", LAS none
                                    ///< (another name: UsageError, nothing written)
  bool in_place = false;            ///< allow the output path to be the input file
  std::string input_path;           ///< the file the cloud came from, to refuse overwriting it
};

/// What a write could not keep (the target format cannot hold it), one line each.
struct WriteReport {
  std::vector<std::string> dropped;
};

Format format_from_extension(const std::string& path);  ///< Unknown if not recognised
Format format_from_name(const std::string& name);  ///< "ply", "xyz", "pcd", "las", "off", "obj"
const char* format_name(Format f);

/// Read a file. Throws IoError naming the file, the line or byte offset, and the problem.
PointCloud read_cloud(const std::string& path, const ReadOptions& opts = {});

/// Write a file atomically: to a temporary file in the target folder, renamed into place.
/// On any error no output file is left. Throws IoError.
WriteReport write_cloud(const std::string& path, const PointCloud& cloud,
                        const WriteOptions& opts = {});

}  // namespace simfilter
