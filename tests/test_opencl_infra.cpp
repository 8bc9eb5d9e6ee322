// test_opencl_infra.cpp: the OpenCL layer itself: devices, embedded sources, program cache, errors.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>
#include <string>

#include "opencl/context.hpp"
#include "opencl/device_list.hpp"
#include "opencl/kernel_sources.hpp"
#include "support/test_support.hpp"

namespace {

using namespace simfilter::ocl;

// Under CI a missing OpenCL device is a failure; elsewhere the test is skipped.
#define REQUIRE_OPENCL()                                                     \
  do {                                                                       \
    if (list_devices().empty()) {                                            \
      if (simfilter_test::in_ci()) FAIL() << "CI=true but no OpenCL device"; \
      GTEST_SKIP() << "no OpenCL device";                                    \
    }                                                                        \
  } while (0)

void write_file(const std::string& path, const std::string& text) {
  std::ofstream out(path);
  out << text;
}

// Points SIMFILTER_KERNEL_DIR at a folder for the lifetime of the object.
struct KernelDirScope {
  explicit KernelDirScope(const std::string& dir) {
    setenv("SIMFILTER_KERNEL_DIR", dir.c_str(), 1);
  }
  ~KernelDirScope() { unsetenv("SIMFILTER_KERNEL_DIR"); }
};

TEST(OpenCLInfra, ErrorNamesAreSymbolic) {
  EXPECT_EQ(error_name(CL_OUT_OF_RESOURCES), "CL_OUT_OF_RESOURCES");
  EXPECT_EQ(error_name(CL_INVALID_KERNEL_NAME), "CL_INVALID_KERNEL_NAME");
  EXPECT_EQ(error_name(-12345), "CL error -12345");
  const OpenCLError e("clFoo", CL_INVALID_VALUE, "detail");
  EXPECT_NE(std::string(e.what()).find("clFoo"), std::string::npos);
  EXPECT_NE(std::string(e.what()).find("CL_INVALID_VALUE"), std::string::npos);
  EXPECT_EQ(e.code(), CL_INVALID_VALUE);
}

// The kernels/ folder of this source tree, found from this file's own path.
std::string source_kernel_dir() {
  std::string here = __FILE__;
  return here.substr(0, here.rfind("tests/")) + "kernels";
}

TEST(OpenCLInfra, EmbeddedSourcesMatchTheKernelFolder) {
  namespace fs = std::filesystem;
  const std::string root = source_kernel_dir();
  std::set<std::string> on_disk;
  for (const char* sub : {"", "common"}) {
    const fs::path dir = fs::path(root) / sub;
    if (!fs::is_directory(dir)) continue;
    for (const auto& e : fs::directory_iterator(dir)) {
      const std::string ext = e.path().extension().string();
      if ((*sub == 0 && ext == ".cl") || (*sub != 0 && ext == ".h"))
        on_disk.insert(fs::relative(e.path(), root).generic_string());
    }
  }
  const auto paths = embedded_paths();
  EXPECT_EQ(std::set<std::string>(paths.begin(), paths.end()), on_disk);
  std::size_t n = 0;
  const EmbeddedSource* src = embedded_sources(&n);
  for (std::size_t i = 0; i < n; ++i) {
    std::ifstream in(root + "/" + src[i].path, std::ios::binary);
    std::ostringstream text;
    text << in.rdbuf();
    EXPECT_EQ(text.str(), src[i].text) << src[i].path << " differs from its embedded copy";
    const std::string p = src[i].path;
    if (p.size() > 3 && p.compare(p.size() - 3, 3, ".cl") == 0) {
      // Every include of a common header is resolved: none is left in the assembled text.
      EXPECT_EQ(assemble_kernel_source(p, "").find("#include \"common/"), std::string::npos) << p;
    }
  }
}

TEST(OpenCLInfra, IncludesResolveOnceFromKernelDir) {
  const std::string dir = simfilter_test::temp_dir();
  std::system(("mkdir -p '" + dir + "/common'").c_str());
  write_file(dir + "/common/a.h", "#define SF_A 7\n");
  write_file(dir + "/common/b.h", "#include \"common/a.h\"\n#define SF_B (SF_A + 1)\n");
  write_file(dir + "/k.cl",
             "#include \"common/a.h\"\n#include \"common/b.h\"\n"
             "__kernel void k(__global int* o) { o[get_global_id(0)] = SF_B; }\n");
  const std::string src = assemble_kernel_source("k.cl", dir);
  // a.h appears once although it is included twice.
  const auto first = src.find("#define SF_A 7");
  ASSERT_NE(first, std::string::npos);
  EXPECT_EQ(src.find("#define SF_A 7", first + 1), std::string::npos);
  EXPECT_NE(src.find("#define SF_B"), std::string::npos);
  EXPECT_THROW(assemble_kernel_source("missing.cl", dir), simfilter::ComputeError);
}

TEST(OpenCLInfra, SelectorPicksByIndexAndName) {
  REQUIRE_OPENCL();
  const auto devs = list_devices();
  const DeviceInfo& d0 = devs.front();
  EXPECT_EQ(select_device(d0.selector()).id, d0.id);
  EXPECT_EQ(select_device(d0.name.substr(0, 6)).id, devs.front().id);
  EXPECT_THROW(select_device("99:99"), simfilter::ComputeError);
  EXPECT_THROW(select_device("no-such-device-name"), simfilter::ComputeError);
}

TEST(OpenCLInfra, ProgramsAreCachedAndKernelsRun) {
  REQUIRE_OPENCL();
  const std::string dir = simfilter_test::temp_dir();
  write_file(dir + "/k.cl",
             "#ifndef ADD\n#define ADD 1\n#endif\n"
             "__kernel void k(__global int* o, uint n) {"
             " size_t i = get_global_id(0); if (i < n) o[i] = (int)i + ADD; }\n");
  KernelDirScope scope(dir);
  Context ctx(select_device());
  cl_program a = ctx.program("k.cl", "-DADD=5");
  cl_program b = ctx.program("k.cl", "-DADD=5");
  EXPECT_EQ(a, b);
  EXPECT_EQ(ctx.builds(), 1);
  ctx.program("k.cl", "-DADD=6");
  EXPECT_EQ(ctx.builds(), 2);

  const cl_uint n = 1000;
  auto buf = ctx.buffer<cl_int>(n);
  Kernel k = ctx.kernel("k.cl", "-DADD=5", "k");
  k.args(buf, n);
  const double t = ctx.run(k, n, 64);
  EXPECT_GE(t, 0.0);
  std::vector<cl_int> out(n);
  read(ctx.queue(), buf, out);
  for (cl_uint i = 0; i < n; ++i) ASSERT_EQ(out[i], static_cast<cl_int>(i) + 5) << i;
}

TEST(OpenCLInfra, SeveralFilesBuildAsOneProgram) {
  REQUIRE_OPENCL();
  const std::string dir = simfilter_test::temp_dir();
  write_file(dir + "/a.cl",
             "__kernel void ka(__global int* o, uint n) {"
             " size_t i = get_global_id(0); if (i < n) o[i] = (int)i + ADD; }\n");
  write_file(dir + "/b.cl",
             "__kernel void kb(__global int* o, uint n) {"
             " size_t i = get_global_id(0); if (i < n) o[i] = (int)i * ADD; }\n");
  write_file(dir + "/bad.cl", "__kernel void kc(__global int* o) { o[0] = undeclared_name; }\n");
  KernelDirScope scope(dir);
  Context ctx(select_device());
  const std::vector<std::string> files = {"a.cl", "b.cl"};
  cl_program prog = ctx.program(files, "-DADD=3");
  EXPECT_EQ(ctx.program(files, "-DADD=3"), prog);
  EXPECT_EQ(ctx.builds(), 1);
  const cl_uint n = 100;
  auto buf = ctx.buffer<cl_int>(n);
  std::vector<cl_int> out(n);
  Kernel ka = ctx.kernel(files, "-DADD=3", "ka");
  ka.args(buf, n);
  ctx.run(ka, n, 64);
  read(ctx.queue(), buf, out);
  for (cl_uint i = 0; i < n; ++i) ASSERT_EQ(out[i], static_cast<cl_int>(i) + 3) << i;
  Kernel kb = ctx.kernel(files, "-DADD=3", "kb");
  kb.args(buf, n);
  ctx.run(kb, n, 64);
  read(ctx.queue(), buf, out);
  for (cl_uint i = 0; i < n; ++i) ASSERT_EQ(out[i], static_cast<cl_int>(i) * 3) << i;
  EXPECT_EQ(ctx.builds(), 1);
  // A failure names every file of the program.
  try {
    ctx.program(std::vector<std::string>{"a.cl", "bad.cl"}, "-DADD=3");
    FAIL() << "build of a broken kernel succeeded";
  } catch (const BuildError& e) {
    EXPECT_NE(std::string(e.what()).find("a.cl + bad.cl"), std::string::npos) << e.what();
    EXPECT_NE(e.log().find("undeclared_name"), std::string::npos) << e.log();
  }
}

TEST(OpenCLInfra, BuildFailureCarriesTheLog) {
  REQUIRE_OPENCL();
  const std::string dir = simfilter_test::temp_dir();
  write_file(dir + "/bad.cl", "__kernel void k(__global int* o) { o[0] = undeclared_name; }\n");
  KernelDirScope scope(dir);
  Context ctx(select_device());
  try {
    ctx.program("bad.cl");
    FAIL() << "build of a broken kernel succeeded";
  } catch (const BuildError& e) {
    EXPECT_EQ(e.code(), CL_BUILD_PROGRAM_FAILURE);
    EXPECT_NE(e.log().find("undeclared_name"), std::string::npos) << e.log();
    EXPECT_NE(std::string(e.what()).find("bad.cl"), std::string::npos);
  }
}

}  // namespace

namespace {

// Each kernel file compiles on its own with the defaults of every tunable.
TEST(OpenCLInfra, EveryKernelFileBuildsWithDefaults) {
  REQUIRE_OPENCL();
  Context ctx(select_device());
  int files = 0;
  for (const auto& p : embedded_paths()) {
    if (p.size() < 3 || p.compare(p.size() - 3, 3, ".cl") != 0) continue;
    ++files;
    try {
      ctx.program(p, "-cl-fp32-correctly-rounded-divide-sqrt");
    } catch (const BuildError& e) {
      ADD_FAILURE() << e.what();
    }
  }
  EXPECT_GE(files, 6);
  EXPECT_EQ(ctx.builds(), files);
}

}  // namespace

namespace {

TEST(OpenCLInfra, DeviceListingFormats) {
  EXPECT_EQ(format_devices_json({}), "{\"platforms\": [], \"selected\": null}\n");
  DeviceInfo d;
  d.platform = 1;
  d.index = 2;
  d.name = "Dev \"quoted\"";
  d.platform_name = "Plat";
  d.type = "gpu";
  const std::string json = format_devices_json({d}, "1:2");
  EXPECT_NE(json.find("\"selector\": \"1:2\""), std::string::npos) << json;
  EXPECT_NE(json.find("Dev \\\"quoted\\\""), std::string::npos) << json;
  EXPECT_NE(json.find("\"selected\": \"1:2\""), std::string::npos) << json;
  EXPECT_NE(format_devices_text({d}).find("1:2  Dev"), std::string::npos);
}

TEST(OpenCLInfra, DevicesCommandListsAndSelects) {
  REQUIRE_OPENCL();
  const DeviceInfo first = list_devices().front();
  std::string out;
  ASSERT_EQ(simfilter_test::run_cli("devices", &out), 0) << out;
  EXPECT_NE(out.find(first.name), std::string::npos) << out;
  ASSERT_EQ(simfilter_test::run_cli("--json devices --device " + first.selector(), &out), 0);
  EXPECT_NE(out.find("\"selected\": \"" + first.selector() + "\""), std::string::npos) << out;
  // A selector that matches nothing is a device error: exit code 4, message names it.
  EXPECT_EQ(simfilter_test::run_cli("devices --device no-such-device", &out), 4) << out;
  EXPECT_NE(out.find("no-such-device"), std::string::npos) << out;
}

}  // namespace
