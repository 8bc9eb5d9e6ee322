// pcd.cpp: PCD v0.7 reader and writer (ascii, binary, binary_compressed).
#include "io/formats.hpp"

namespace simfilter::io {
PointCloud read_pcd(const FileBuffer& f) {
  fail(f.path, "PCD reading is not built yet");
}
void write_pcd(const std::string& path, const PointCloud&, const std::string&, WriteReport&) {
  fail(path, "PCD writing is not built yet");
}
}  // namespace simfilter::io
