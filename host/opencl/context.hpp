// context.hpp: OpenCL device enumeration and selection, and a reusable compute context that
// owns a queue and caches built programs per (file, options).
#pragma once
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "opencl/cl.hpp"

namespace simfilter::ocl {

/// One OpenCL device as `simfilter devices` shows it.
struct DeviceInfo {
  int platform = 0;  ///< platform index, as in the selector "P:D"
  int index = 0;     ///< device index within its platform
  cl_platform_id platform_id = nullptr;
  cl_device_id id = nullptr;
  std::string platform_name, platform_vendor, platform_version;
  std::string name, vendor, version, driver_version;
  std::string type;  ///< "gpu", "cpu", "accelerator", "other"
  cl_uint compute_units = 0;
  cl_ulong global_mem = 0;  ///< bytes
  cl_ulong max_alloc = 0;   ///< CL_DEVICE_MAX_MEM_ALLOC_SIZE, bytes
  cl_ulong local_mem = 0;   ///< bytes
  std::size_t max_work_group = 0;
  std::string selector() const { return std::to_string(platform) + ":" + std::to_string(index); }
};

/// Every device of every platform; empty when no OpenCL platform is installed.
std::vector<DeviceInfo> list_devices();

/// Picks a device. selector: "P:D" (platform and device index), or a case-insensitive substring
/// of the device or platform name; "" uses the environment variable SIMFILTER_DEVICE when set,
/// else the first GPU, else the first device. Throws ComputeError when nothing matches.
DeviceInfo select_device(const std::string& selector = "");

/// Device, context, a profiling queue and a program cache. Built programs are kept for the
/// lifetime of the object, so a caller that keeps it pays each compile once. Thread-safe.
class Context {
 public:
  explicit Context(const DeviceInfo& device);
  /// Context on select_device(selector).
  static std::shared_ptr<Context> create(const std::string& selector = "");

  const DeviceInfo& device() const { return device_; }
  cl_context context() const { return ctx_.get(); }
  cl_command_queue queue() const { return queue_.get(); }

  /// The program of kernels/<file> built with options (e.g. "-DWG_SIZE=64"), from the cache
  /// when built before. Throws BuildError with the build log on failure.
  cl_program program(const std::string& file, const std::string& options = "");
  /// One program of several kernel files (each assembled as program() does, then joined), for
  /// kernels that share their options: a driver's cost per program build is paid once.
  cl_program program(const std::vector<std::string>& files, const std::string& options);
  Kernel kernel(const std::string& file, const std::string& options, const char* name) {
    return Kernel(program(file, options), name);
  }
  Kernel kernel(const std::vector<std::string>& files, const std::string& options,
                const char* name) {
    return Kernel(program(files, options), name);
  }
  /// Programs compiled so far (not counting cache hits).
  int builds() const;
  /// True the first time it is asked about this kernel (its program and name) on this context:
  /// the launch a driver may finish compiling it in.
  bool first_launch(const Kernel& k);
  /// Names of the kernels launched on this context so far, for tests of which ones a stage runs.
  std::set<std::string> launched_kernels() const;

  template <class T>
  Buffer<T> buffer(std::size_t n, cl_mem_flags flags = CL_MEM_READ_WRITE,
                   const T* host = nullptr) const {
    return Buffer<T>(ctx_.get(), flags, n, host);
  }
  template <class T>
  Buffer<T> upload(const std::vector<T>& host, cl_mem_flags flags = CL_MEM_READ_ONLY) const {
    return Buffer<T>(ctx_.get(), flags, host.size(), host.data());
  }

  /// Enqueues a 1-D range of n work-items (rounded up to a multiple of local), waits for it and
  /// returns its profiled device time in seconds.
  double run(const Kernel& k, std::size_t n, std::size_t local);

 private:
  DeviceInfo device_;
  Handle<cl_context> ctx_;
  Handle<cl_command_queue> queue_;
  mutable std::mutex mutex_;
  std::map<std::string, Handle<cl_program>> cache_;
  std::set<std::pair<cl_program, std::string>> launched_;
  int builds_ = 0;
};

}  // namespace simfilter::ocl
