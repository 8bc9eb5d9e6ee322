// cl.hpp: a thin RAII layer over the OpenCL C API; every failure is an OpenCLError.
#pragma once
#ifndef CL_TARGET_OPENCL_VERSION
#define CL_TARGET_OPENCL_VERSION 120
#endif
#include <CL/cl.h>

#include <cstddef>
#include <simfilter/error.hpp>
#include <string>
#include <utility>
#include <vector>

namespace simfilter::ocl {

/// Name of an OpenCL error code ("CL_OUT_OF_RESOURCES"), or "CL error <n>" when unknown.
std::string error_name(cl_int code);

/// An OpenCL call failed: what() names the call and the error code.
class OpenCLError : public ComputeError {
 public:
  OpenCLError(const std::string& call, cl_int code, const std::string& detail = "");
  cl_int code() const { return code_; }
  const std::string& call() const { return call_; }

 private:
  std::string call_;
  cl_int code_;
};

/// clBuildProgram failed: carries the device's build log.
class BuildError : public OpenCLError {
 public:
  BuildError(const std::string& program, cl_int code, std::string log);
  const std::string& log() const { return log_; }

 private:
  std::string log_;
};

/// Throws OpenCLError(call, code) unless code is CL_SUCCESS.
inline void check(cl_int code, const char* call) {
  if (code != CL_SUCCESS) throw OpenCLError(call, code);
}

namespace detail {
template <class T>
struct HandleTraits;
#define SIMFILTER_CL_HANDLE_TRAITS(T, retain, release)   \
  template <>                                            \
  struct HandleTraits<T> {                               \
    static cl_int do_retain(T h) { return retain(h); }   \
    static cl_int do_release(T h) { return release(h); } \
  };
SIMFILTER_CL_HANDLE_TRAITS(cl_context, clRetainContext, clReleaseContext)
SIMFILTER_CL_HANDLE_TRAITS(cl_command_queue, clRetainCommandQueue, clReleaseCommandQueue)
SIMFILTER_CL_HANDLE_TRAITS(cl_mem, clRetainMemObject, clReleaseMemObject)
SIMFILTER_CL_HANDLE_TRAITS(cl_program, clRetainProgram, clReleaseProgram)
SIMFILTER_CL_HANDLE_TRAITS(cl_kernel, clRetainKernel, clReleaseKernel)
SIMFILTER_CL_HANDLE_TRAITS(cl_event, clRetainEvent, clReleaseEvent)
#undef SIMFILTER_CL_HANDLE_TRAITS
}  // namespace detail

/// Owns one reference to an OpenCL object; copies retain, destruction releases.
template <class T>
class Handle {
 public:
  Handle() = default;
  /// Takes ownership of a reference the caller already holds (as returned by clCreate*).
  explicit Handle(T h) : h_(h) {}
  Handle(const Handle& o) : h_(o.h_) {
    if (h_) detail::HandleTraits<T>::do_retain(h_);
  }
  Handle(Handle&& o) noexcept : h_(std::exchange(o.h_, nullptr)) {}
  Handle& operator=(Handle o) noexcept {
    std::swap(h_, o.h_);
    return *this;
  }
  ~Handle() {
    if (h_) detail::HandleTraits<T>::do_release(h_);
  }
  T get() const { return h_; }
  explicit operator bool() const { return h_ != nullptr; }

 private:
  T h_ = nullptr;
};

/// A device buffer of n elements of T.
template <class T>
class Buffer {
 public:
  Buffer() = default;
  Buffer(cl_context ctx, cl_mem_flags flags, std::size_t n, const T* host = nullptr) : n_(n) {
    cl_int err = CL_SUCCESS;
    // A zero-sized buffer is invalid in OpenCL; keep one element so kernels get a valid pointer.
    const std::size_t bytes = (n ? n : 1) * sizeof(T);
    // Host data is copied, unless the caller asks CL_MEM_USE_HOST_PTR (the buffer then aliases
    // the host array, which must outlive it unchanged: zero-copy on a CPU device).
    const bool use = (flags & CL_MEM_USE_HOST_PTR) && host && n;
    flags &= ~static_cast<cl_mem_flags>(CL_MEM_USE_HOST_PTR);
    if (host && n) flags |= use ? CL_MEM_USE_HOST_PTR : CL_MEM_COPY_HOST_PTR;
    mem_ = Handle<cl_mem>(
        clCreateBuffer(ctx, flags, bytes, host && n ? const_cast<T*>(host) : nullptr, &err));
    check(err, "clCreateBuffer");
  }
  cl_mem get() const { return mem_.get(); }
  std::size_t size() const { return n_; }
  std::size_t bytes() const { return n_ * sizeof(T); }

 private:
  Handle<cl_mem> mem_;
  std::size_t n_ = 0;
};

/// A kernel object with typed argument setters.
class Kernel {
 public:
  Kernel() = default;
  Kernel(cl_program program, const char* name);
  cl_kernel get() const { return k_.get(); }
  const std::string& name() const { return name_; }

  template <class T>
  void arg(cl_uint index, const T& value) {
    set_raw(index, sizeof(T), &value);
  }
  template <class T>
  void arg(cl_uint index, const Buffer<T>& buf) {
    cl_mem m = buf.get();
    set_raw(index, sizeof(cl_mem), &m);
  }
  /// Sets every argument in order.
  template <class... A>
  void args(const A&... a) {
    cl_uint i = 0;
    (arg(i++, a), ...);
  }

 private:
  void set_raw(cl_uint index, std::size_t size, const void* value);
  Handle<cl_kernel> k_;
  std::string name_;
};

/// Profiled start/end of an enqueued command, in seconds.
double event_seconds(cl_event ev);

/// Blocking helpers on a queue.
void write_buffer(cl_command_queue q, cl_mem buf, std::size_t offset, std::size_t bytes,
                  const void* host);
void read_buffer(cl_command_queue q, cl_mem buf, std::size_t offset, std::size_t bytes, void* host);

template <class T>
void write(cl_command_queue q, const Buffer<T>& buf, const std::vector<T>& host) {
  if (!host.empty()) write_buffer(q, buf.get(), 0, host.size() * sizeof(T), host.data());
}
template <class T>
void read(cl_command_queue q, const Buffer<T>& buf, std::vector<T>& host) {
  if (!host.empty()) read_buffer(q, buf.get(), 0, host.size() * sizeof(T), host.data());
}

/// String and scalar queries.
std::string platform_string(cl_platform_id p, cl_platform_info what);
std::string device_string(cl_device_id d, cl_device_info what);
template <class T>
T device_value(cl_device_id d, cl_device_info what) {
  T v{};
  check(clGetDeviceInfo(d, what, sizeof(T), &v, nullptr), "clGetDeviceInfo");
  return v;
}

}  // namespace simfilter::ocl
