// test_support.cpp: implementation of the shared test helpers.
#include "support/test_support.hpp"

#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <random>
#include <sstream>
#include <vector>

namespace fs = std::filesystem;

namespace simfilter_test {

std::string data_dir() {
  if (const char* env = std::getenv("SIMFILTER_DATA_DIR")) {
    if (fs::is_directory(env)) return env;
  }
  if (fs::is_directory(SIMFILTER_TEST_DATA_DIR)) return SIMFILTER_TEST_DATA_DIR;
  return "";
}

std::string data_file(const std::string& rel) {
  const std::string d = data_dir();
  return d.empty() ? std::string() : (fs::path(d) / rel).string();
}

bool has_data(const std::string& rel) {
  const std::string f = data_file(rel);
  return !f.empty() && fs::exists(f);
}

namespace {
struct TempRoot {
  std::string path;
  ~TempRoot() {
    std::error_code ec;
    if (!path.empty()) fs::remove_all(path, ec);
  }
};
TempRoot g_root;
std::mutex g_mutex;
int g_counter = 0;
}  // namespace

std::string temp_dir() {
  std::lock_guard<std::mutex> lock(g_mutex);
  if (g_root.path.empty()) {
    std::string tmpl = (fs::temp_directory_path() / "simfilter_test_XXXXXX").string();
    std::vector<char> buf(tmpl.begin(), tmpl.end());
    buf.push_back('\0');
    if (!mkdtemp(buf.data())) std::abort();
    g_root.path = buf.data();
  }
  fs::path p = fs::path(g_root.path) / ("t" + std::to_string(g_counter++));
  fs::create_directories(p);
  return p.string();
}

std::string tmp(const std::string& name) {
  return (fs::path(temp_dir()) / name).string();
}

std::string reference_denoise_args(const std::string& in, const std::string& out, double radius) {
  return "--json denoise " + in + " -o " + out + " --backend reference --radius " +
         std::to_string(radius);
}

std::string slurp(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

void noisy_cube(std::size_t n, double sigma, std::uint64_t seed, std::vector<double>& x,
                std::vector<double>& y, std::vector<double>& z) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::uniform_int_distribution<int> face(0, 5);
  std::normal_distribution<double> g(0.0, sigma);
  for (std::size_t i = 0; i < n; ++i) {
    const int f = face(rng);
    double p[3] = {u(rng), u(rng), u(rng)};
    p[f / 2] = (f % 2) ? 1.0 : -1.0;
    x.push_back(p[0] + g(rng));
    y.push_back(p[1] + g(rng));
    z.push_back(p[2] + g(rng));
  }
}

double cube_surface_distance(double x, double y, double z, double half) {
  const double q[3] = {std::fabs(x) - half, std::fabs(y) - half, std::fabs(z) - half};
  double out = 0.0, in = -1e300;
  for (double v : q) {
    out += std::max(v, 0.0) * std::max(v, 0.0);
    in = std::max(in, v);
  }
  return std::fabs(std::sqrt(out) + std::min(in, 0.0));
}

double uniform01(std::mt19937& g) {
  return (g() + 0.5) / 4294967296.0;
}

double gaussian(std::mt19937& g) {
  const double u1 = uniform01(g), u2 = uniform01(g);
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(6.283185307179586 * u2);
}

double json_number(const std::string& json, const std::string& key) {
  const std::string tag = "\"" + key + "\":";
  const std::size_t at = json.find(tag);
  if (at == std::string::npos) return std::nan("");
  return std::strtod(json.c_str() + at + tag.size(), nullptr);
}

int run_cli(const std::string& args, std::string* output) {
  const std::string cmd = std::string("'") + SIMFILTER_CLI_PATH + "' " + args + " 2>&1";
  FILE* pipe = popen(cmd.c_str(), "r");
  if (!pipe) return -1;
  std::array<char, 4096> buf{};
  std::string out;
  size_t got;
  while ((got = fread(buf.data(), 1, buf.size(), pipe)) > 0) out.append(buf.data(), got);
  const int status = pclose(pipe);
  if (output) *output = out;
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

bool in_ci() {
  const char* ci = std::getenv("CI");
  return ci && std::string(ci) == "true";
}

}  // namespace simfilter_test
