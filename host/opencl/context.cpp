// context.cpp: device enumeration, selection, and the program cache.
#include "opencl/context.hpp"

#include <algorithm>
#include <cctype>
#include <cstdlib>

#include "opencl/kernel_sources.hpp"

namespace simfilter::ocl {

namespace {

std::string lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

std::string type_name(cl_device_type t) {
  if (t & CL_DEVICE_TYPE_GPU) return "gpu";
  if (t & CL_DEVICE_TYPE_CPU) return "cpu";
  if (t & CL_DEVICE_TYPE_ACCELERATOR) return "accelerator";
  return "other";
}

bool parse_index(const std::string& s, int* p, int* d) {
  const std::size_t colon = s.find(':');
  if (colon == std::string::npos || colon == 0 || colon + 1 == s.size()) return false;
  for (std::size_t i = 0; i < s.size(); ++i)
    if (i != colon && !std::isdigit(static_cast<unsigned char>(s[i]))) return false;
  *p = std::atoi(s.substr(0, colon).c_str());
  *d = std::atoi(s.substr(colon + 1).c_str());
  return true;
}

}  // namespace

std::vector<DeviceInfo> list_devices() {
  cl_uint np = 0;
  const cl_int err = clGetPlatformIDs(0, nullptr, &np);
  // No ICD or no platform: an empty list, not an error.
  if (err == -1001 /* CL_PLATFORM_NOT_FOUND_KHR */ || np == 0) return {};
  check(err, "clGetPlatformIDs");
  std::vector<cl_platform_id> platforms(np);
  check(clGetPlatformIDs(np, platforms.data(), nullptr), "clGetPlatformIDs");
  std::vector<DeviceInfo> out;
  for (cl_uint p = 0; p < np; ++p) {
    cl_uint nd = 0;
    const cl_int e = clGetDeviceIDs(platforms[p], CL_DEVICE_TYPE_ALL, 0, nullptr, &nd);
    if (e == CL_DEVICE_NOT_FOUND || nd == 0) continue;
    check(e, "clGetDeviceIDs");
    std::vector<cl_device_id> devs(nd);
    check(clGetDeviceIDs(platforms[p], CL_DEVICE_TYPE_ALL, nd, devs.data(), nullptr),
          "clGetDeviceIDs");
    for (cl_uint d = 0; d < nd; ++d) {
      DeviceInfo info;
      info.platform = static_cast<int>(p);
      info.index = static_cast<int>(d);
      info.platform_id = platforms[p];
      info.id = devs[d];
      info.platform_name = platform_string(platforms[p], CL_PLATFORM_NAME);
      info.platform_vendor = platform_string(platforms[p], CL_PLATFORM_VENDOR);
      info.platform_version = platform_string(platforms[p], CL_PLATFORM_VERSION);
      info.name = device_string(devs[d], CL_DEVICE_NAME);
      info.vendor = device_string(devs[d], CL_DEVICE_VENDOR);
      info.version = device_string(devs[d], CL_DEVICE_VERSION);
      info.driver_version = device_string(devs[d], CL_DRIVER_VERSION);
      info.type = type_name(device_value<cl_device_type>(devs[d], CL_DEVICE_TYPE));
      info.compute_units = device_value<cl_uint>(devs[d], CL_DEVICE_MAX_COMPUTE_UNITS);
      info.global_mem = device_value<cl_ulong>(devs[d], CL_DEVICE_GLOBAL_MEM_SIZE);
      info.max_alloc = device_value<cl_ulong>(devs[d], CL_DEVICE_MAX_MEM_ALLOC_SIZE);
      info.local_mem = device_value<cl_ulong>(devs[d], CL_DEVICE_LOCAL_MEM_SIZE);
      info.max_work_group = device_value<std::size_t>(devs[d], CL_DEVICE_MAX_WORK_GROUP_SIZE);
      out.push_back(std::move(info));
    }
  }
  return out;
}

DeviceInfo select_device(const std::string& selector) {
  std::string sel = selector;
  if (sel.empty()) {
    if (const char* env = std::getenv("SIMFILTER_DEVICE")) sel = env;
  }
  const std::vector<DeviceInfo> devs = list_devices();
  if (devs.empty()) throw ComputeError("no OpenCL device found (no platform or no device)");
  if (sel.empty()) {
    for (const auto& d : devs)
      if (d.type == "gpu") return d;
    return devs.front();
  }
  int p = 0, d = 0;
  if (parse_index(sel, &p, &d)) {
    for (const auto& info : devs)
      if (info.platform == p && info.index == d) return info;
    throw ComputeError("OpenCL device '" + sel + "' not found (see `simfilter devices`)");
  }
  const std::string want = lower(sel);
  for (const auto& info : devs)
    if (lower(info.name).find(want) != std::string::npos) return info;
  for (const auto& info : devs)
    if (lower(info.platform_name).find(want) != std::string::npos) return info;
  throw ComputeError("no OpenCL device matches '" + sel + "' (see `simfilter devices`)");
}

Context::Context(const DeviceInfo& device) : device_(device) {
  cl_int err = CL_SUCCESS;
  const cl_context_properties props[] = {
      CL_CONTEXT_PLATFORM, reinterpret_cast<cl_context_properties>(device.platform_id), 0};
  ctx_ = Handle<cl_context>(clCreateContext(props, 1, &device.id, nullptr, nullptr, &err));
  check(err, "clCreateContext");
  queue_ = Handle<cl_command_queue>(
      clCreateCommandQueue(ctx_.get(), device.id, CL_QUEUE_PROFILING_ENABLE, &err));
  check(err, "clCreateCommandQueue");
}

std::shared_ptr<Context> Context::create(const std::string& selector) {
  return std::make_shared<Context>(select_device(selector));
}

cl_program Context::program(const std::string& file, const std::string& options) {
  return program(std::vector<std::string>{file}, options);
}

cl_program Context::program(const std::vector<std::string>& files, const std::string& options) {
  const std::string dir = kernel_dir_from_env();
  std::string file;  // the files' names, for the cache key and the build error
  for (const std::string& f : files) file += (file.empty() ? "" : " + ") + f;
  const std::string key = file + '\n' + options + '\n' + dir;
  std::lock_guard<std::mutex> lock(mutex_);
  auto it = cache_.find(key);
  if (it != cache_.end()) return it->second.get();
  std::string src;
  for (const std::string& f : files)
    src += (src.empty() ? "" : "\n") + assemble_kernel_source(f, dir);
  const char* text = src.c_str();
  const std::size_t len = src.size();
  cl_int err = CL_SUCCESS;
  Handle<cl_program> prog(clCreateProgramWithSource(ctx_.get(), 1, &text, &len, &err));
  check(err, "clCreateProgramWithSource");
  // No -cl-fast-relaxed-math and no contraction (the kernels say FP_CONTRACT OFF), so the
  // device rounds like the host. -w: PoCL prints its compiler's warning count on stderr (about
  // the vector ABI of its own builtins, not about our code) on every first build; they stay on
  // for kernel development (SIMFILTER_KERNEL_DIR).
  const std::string opts = std::string("-cl-std=CL1.2 ") + (dir.empty() ? "-w " : "") + options;
  err = clBuildProgram(prog.get(), 1, &device_.id, opts.c_str(), nullptr, nullptr);
  if (err != CL_SUCCESS) {
    std::string log;
    std::size_t n = 0;
    if (clGetProgramBuildInfo(prog.get(), device_.id, CL_PROGRAM_BUILD_LOG, 0, nullptr, &n) ==
            CL_SUCCESS &&
        n > 0) {
      log.resize(n);
      clGetProgramBuildInfo(prog.get(), device_.id, CL_PROGRAM_BUILD_LOG, n, log.data(), nullptr);
      while (!log.empty() && log.back() == '\0') log.pop_back();
    }
    throw BuildError(file + " [" + opts + "]", err, log);
  }
  ++builds_;
  cl_program raw = prog.get();
  cache_.emplace(key, std::move(prog));
  return raw;
}

bool Context::first_launch(const Kernel& k) {
  cl_program prog = nullptr;
  check(clGetKernelInfo(k.get(), CL_KERNEL_PROGRAM, sizeof prog, &prog, nullptr),
        "clGetKernelInfo");
  std::lock_guard<std::mutex> lock(mutex_);
  return launched_.insert({prog, k.name()}).second;
}

std::set<std::string> Context::launched_kernels() const {
  std::lock_guard<std::mutex> lock(mutex_);
  std::set<std::string> names;
  for (const auto& pk : launched_) names.insert(pk.second);
  return names;
}

int Context::builds() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return builds_;
}

double Context::run(const Kernel& k, std::size_t n, std::size_t local) {
  if (n == 0) return 0.0;
  const std::size_t global = (n + local - 1) / local * local;
  cl_event ev = nullptr;
  const cl_int err =
      clEnqueueNDRangeKernel(queue_.get(), k.get(), 1, nullptr, &global, &local, 0, nullptr, &ev);
  if (err != CL_SUCCESS) throw OpenCLError("clEnqueueNDRangeKernel", err, k.name());
  Handle<cl_event> event(ev);
  const cl_int werr = clWaitForEvents(1, &ev);
  if (werr != CL_SUCCESS) throw OpenCLError("clWaitForEvents", werr, k.name());
  return event_seconds(ev);
}

}  // namespace simfilter::ocl
