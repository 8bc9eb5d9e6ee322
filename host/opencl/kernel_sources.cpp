// kernel_sources.cpp: looks up embedded kernel files and inlines their common/ headers.
#include "opencl/kernel_sources.hpp"

#include <cstdlib>
#include <fstream>
#include <set>
#include <simfilter/error.hpp>
#include <sstream>

namespace simfilter::ocl {

namespace {

bool read_text(const std::string& dir, const std::string& file, std::string* out) {
  if (!dir.empty()) {
    std::ifstream in(dir + "/" + file, std::ios::binary);
    if (!in) return false;
    std::ostringstream ss;
    ss << in.rdbuf();
    *out = ss.str();
    return true;
  }
  std::size_t n = 0;
  const EmbeddedSource* src = embedded_sources(&n);
  for (std::size_t i = 0; i < n; ++i) {
    if (file == src[i].path) {
      *out = src[i].text;
      return true;
    }
  }
  return false;
}

// The quoted target of a line `#include "common/..."` (leading blanks allowed), or "".
std::string include_target(const std::string& line) {
  std::size_t p = line.find_first_not_of(" \t");
  if (p == std::string::npos || line[p] != '#') return "";
  p = line.find_first_not_of(" \t", p + 1);
  if (p == std::string::npos || line.compare(p, 7, "include") != 0) return "";
  const std::size_t open = line.find('"', p + 7);
  if (open == std::string::npos) return "";
  const std::size_t close = line.find('"', open + 1);
  if (close == std::string::npos) return "";
  std::string target = line.substr(open + 1, close - open - 1);
  return target.compare(0, 7, "common/") == 0 ? target : "";
}

void expand(const std::string& dir, const std::string& file, const std::string& from,
            std::set<std::string>& done, std::string& out) {
  std::string text;
  if (!read_text(dir, file, &text)) {
    throw ComputeError("OpenCL kernel source '" + file + "' not found" +
                       (dir.empty() ? std::string(" among the embedded kernels")
                                    : " in SIMFILTER_KERNEL_DIR '" + dir + "'") +
                       (from.empty() ? std::string() : " (included from " + from + ")"));
  }
  std::istringstream in(text);
  std::string line;
  int number = 0;
  // #line keeps the build log's line numbers pointing into the original files.
  out += "#line 1 \"" + file + "\"\n";
  while (std::getline(in, line)) {
    ++number;
    const std::string target = include_target(line);
    if (target.empty()) {
      out += line;
      out += '\n';
      continue;
    }
    if (done.insert(target).second)
      expand(dir, target, file + ":" + std::to_string(number), done, out);
    out += "#line " + std::to_string(number + 1) + " \"" + file + "\"\n";
  }
}

}  // namespace

std::vector<std::string> embedded_paths() {
  std::size_t n = 0;
  const EmbeddedSource* src = embedded_sources(&n);
  std::vector<std::string> out;
  for (std::size_t i = 0; i < n; ++i) out.emplace_back(src[i].path);
  return out;
}

std::string kernel_dir_from_env() {
  const char* env = std::getenv("SIMFILTER_KERNEL_DIR");
  return env ? std::string(env) : std::string();
}

std::string assemble_kernel_source(const std::string& file, const std::string& kernel_dir) {
  const std::string dir = kernel_dir.empty() ? kernel_dir_from_env() : kernel_dir;
  std::set<std::string> done;
  std::string out;
  expand(dir, file, "", done, out);
  return out;
}

}  // namespace simfilter::ocl
