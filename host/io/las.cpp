// las.cpp: LAS 1.0-1.4 reader and writer (uncompressed, point formats 0-10).
#include "io/formats.hpp"

namespace simfilter::io {
PointCloud read_las(const FileBuffer& f) {
  fail(f.path, "LAS reading is not built yet");
}
void write_las(const std::string& path, const PointCloud&, WriteReport&) {
  fail(path, "LAS writing is not built yet");
}
}  // namespace simfilter::io
