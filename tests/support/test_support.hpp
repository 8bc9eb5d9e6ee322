// test_support.hpp: helpers shared by the tests (data folder, temporary folders, running the CLI).
#pragma once
#include <cstddef>
#include <cstdint>
#include <random>
#include <string>
#include <vector>

namespace simfilter_test {

/// Folder of the real clouds (../shared/data), or "" if absent. Tests that need it skip when
/// it is absent, except under CI=true where its absence is a failure.
std::string data_dir();
/// Path of a file under data_dir(); calls GTEST_SKIP-compatible logic via has_data().
std::string data_file(const std::string& rel);
bool has_data(const std::string& rel);

/// A fresh empty folder under the system temp dir, removed at process exit.
std::string temp_dir();
/// Path of a file called `name` in a fresh temp_dir().
std::string tmp(const std::string& name);

/// The whole file's bytes ("" if it cannot be opened).
std::string slurp(const std::string& path);

/// n noisy samples of the surface of the cube [-1, 1]^3 (Gaussian noise sigma in length units,
/// fixed seed), appended to x, y, z.
void noisy_cube(std::size_t n, double sigma, std::uint64_t seed, std::vector<double>& x,
                std::vector<double>& y, std::vector<double>& z);

/// Exact distance from (x, y, z) to the surface of the cube [-half, half]^3.
double cube_surface_distance(double x, double y, double z, double half = 1.0);

/// Uniform in [0, 1) and standard Gaussian (Box-Muller) draws from the 32-bit Mersenne
/// twister, whose output sequence the C++ standard fixes: the same numbers with every standard
/// library, which std::uniform_real_distribution and std::normal_distribution do not promise.
double uniform01(std::mt19937& g);
double gaussian(std::mt19937& g);

/// Run the simfilter CLI with the given argument string; returns the exit code and captures
/// stdout+stderr into *output.
int run_cli(const std::string& args, std::string* output = nullptr);

/// The arguments of a `--json denoise` run of `in` to `out` on the reference backend at the given
/// radius, for run_cli (the CLI tests of the base choice and the sides).
std::string reference_denoise_args(const std::string& in, const std::string& out, double radius);

/// The number after `"key":` in a JSON report (the first such key), or NaN if absent.
double json_number(const std::string& json, const std::string& key);

/// True when running under CI (environment CI=true).
bool in_ci();

}  // namespace simfilter_test
