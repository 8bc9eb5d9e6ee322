// cl.cpp: OpenCL error names, exceptions and the out-of-line parts of the RAII layer.
#include "opencl/cl.hpp"

namespace simfilter::ocl {

std::string error_name(cl_int code) {
  switch (code) {
#define SF_CASE(c) \
  case c:          \
    return #c;
    SF_CASE(CL_SUCCESS)
    SF_CASE(CL_DEVICE_NOT_FOUND)
    SF_CASE(CL_DEVICE_NOT_AVAILABLE)
    SF_CASE(CL_COMPILER_NOT_AVAILABLE)
    SF_CASE(CL_MEM_OBJECT_ALLOCATION_FAILURE)
    SF_CASE(CL_OUT_OF_RESOURCES)
    SF_CASE(CL_OUT_OF_HOST_MEMORY)
    SF_CASE(CL_PROFILING_INFO_NOT_AVAILABLE)
    SF_CASE(CL_MEM_COPY_OVERLAP)
    SF_CASE(CL_IMAGE_FORMAT_MISMATCH)
    SF_CASE(CL_IMAGE_FORMAT_NOT_SUPPORTED)
    SF_CASE(CL_BUILD_PROGRAM_FAILURE)
    SF_CASE(CL_MAP_FAILURE)
    SF_CASE(CL_MISALIGNED_SUB_BUFFER_OFFSET)
    SF_CASE(CL_EXEC_STATUS_ERROR_FOR_EVENTS_IN_WAIT_LIST)
    SF_CASE(CL_COMPILE_PROGRAM_FAILURE)
    SF_CASE(CL_LINKER_NOT_AVAILABLE)
    SF_CASE(CL_LINK_PROGRAM_FAILURE)
    SF_CASE(CL_DEVICE_PARTITION_FAILED)
    SF_CASE(CL_KERNEL_ARG_INFO_NOT_AVAILABLE)
    SF_CASE(CL_INVALID_VALUE)
    SF_CASE(CL_INVALID_DEVICE_TYPE)
    SF_CASE(CL_INVALID_PLATFORM)
    SF_CASE(CL_INVALID_DEVICE)
    SF_CASE(CL_INVALID_CONTEXT)
    SF_CASE(CL_INVALID_QUEUE_PROPERTIES)
    SF_CASE(CL_INVALID_COMMAND_QUEUE)
    SF_CASE(CL_INVALID_HOST_PTR)
    SF_CASE(CL_INVALID_MEM_OBJECT)
    SF_CASE(CL_INVALID_IMAGE_FORMAT_DESCRIPTOR)
    SF_CASE(CL_INVALID_IMAGE_SIZE)
    SF_CASE(CL_INVALID_SAMPLER)
    SF_CASE(CL_INVALID_BINARY)
    SF_CASE(CL_INVALID_BUILD_OPTIONS)
    SF_CASE(CL_INVALID_PROGRAM)
    SF_CASE(CL_INVALID_PROGRAM_EXECUTABLE)
    SF_CASE(CL_INVALID_KERNEL_NAME)
    SF_CASE(CL_INVALID_KERNEL_DEFINITION)
    SF_CASE(CL_INVALID_KERNEL)
    SF_CASE(CL_INVALID_ARG_INDEX)
    SF_CASE(CL_INVALID_ARG_VALUE)
    SF_CASE(CL_INVALID_ARG_SIZE)
    SF_CASE(CL_INVALID_KERNEL_ARGS)
    SF_CASE(CL_INVALID_WORK_DIMENSION)
    SF_CASE(CL_INVALID_WORK_GROUP_SIZE)
    SF_CASE(CL_INVALID_WORK_ITEM_SIZE)
    SF_CASE(CL_INVALID_GLOBAL_OFFSET)
    SF_CASE(CL_INVALID_EVENT_WAIT_LIST)
    SF_CASE(CL_INVALID_EVENT)
    SF_CASE(CL_INVALID_OPERATION)
    SF_CASE(CL_INVALID_GL_OBJECT)
    SF_CASE(CL_INVALID_BUFFER_SIZE)
    SF_CASE(CL_INVALID_MIP_LEVEL)
    SF_CASE(CL_INVALID_GLOBAL_WORK_SIZE)
    SF_CASE(CL_INVALID_PROPERTY)
    SF_CASE(CL_INVALID_IMAGE_DESCRIPTOR)
    SF_CASE(CL_INVALID_COMPILER_OPTIONS)
    SF_CASE(CL_INVALID_LINKER_OPTIONS)
    SF_CASE(CL_INVALID_DEVICE_PARTITION_COUNT)
#undef SF_CASE
    case -1001:
      return "CL_PLATFORM_NOT_FOUND_KHR";
    default:
      return "CL error " + std::to_string(code);
  }
}

OpenCLError::OpenCLError(const std::string& call, cl_int code, const std::string& detail)
    : ComputeError(call + " failed: " + error_name(code) + (detail.empty() ? "" : ": " + detail)),
      call_(call),
      code_(code) {}

BuildError::BuildError(const std::string& program, cl_int code, std::string log)
    : OpenCLError("clBuildProgram", code, program + "\n--- build log ---\n" + log),
      log_(std::move(log)) {}

Kernel::Kernel(cl_program program, const char* name) : name_(name) {
  cl_int err = CL_SUCCESS;
  k_ = Handle<cl_kernel>(clCreateKernel(program, name, &err));
  if (err != CL_SUCCESS) throw OpenCLError("clCreateKernel", err, name_);
}

void Kernel::set_raw(cl_uint index, std::size_t size, const void* value) {
  const cl_int err = clSetKernelArg(k_.get(), index, size, value);
  if (err != CL_SUCCESS)
    throw OpenCLError("clSetKernelArg", err, name_ + " argument " + std::to_string(index));
}

double event_seconds(cl_event ev) {
  cl_ulong t0 = 0, t1 = 0;
  check(clGetEventProfilingInfo(ev, CL_PROFILING_COMMAND_START, sizeof(t0), &t0, nullptr),
        "clGetEventProfilingInfo");
  check(clGetEventProfilingInfo(ev, CL_PROFILING_COMMAND_END, sizeof(t1), &t1, nullptr),
        "clGetEventProfilingInfo");
  return t1 > t0 ? static_cast<double>(t1 - t0) * 1e-9 : 0.0;
}

void write_buffer(cl_command_queue q, cl_mem buf, std::size_t offset, std::size_t bytes,
                  const void* host) {
  check(clEnqueueWriteBuffer(q, buf, CL_TRUE, offset, bytes, host, 0, nullptr, nullptr),
        "clEnqueueWriteBuffer");
}

void read_buffer(cl_command_queue q, cl_mem buf, std::size_t offset, std::size_t bytes,
                 void* host) {
  check(clEnqueueReadBuffer(q, buf, CL_TRUE, offset, bytes, host, 0, nullptr, nullptr),
        "clEnqueueReadBuffer");
}

std::string platform_string(cl_platform_id p, cl_platform_info what) {
  std::size_t n = 0;
  check(clGetPlatformInfo(p, what, 0, nullptr, &n), "clGetPlatformInfo");
  std::string s(n, '\0');
  check(clGetPlatformInfo(p, what, n, s.data(), nullptr), "clGetPlatformInfo");
  while (!s.empty() && s.back() == '\0') s.pop_back();
  return s;
}

std::string device_string(cl_device_id d, cl_device_info what) {
  std::size_t n = 0;
  check(clGetDeviceInfo(d, what, 0, nullptr, &n), "clGetDeviceInfo");
  std::string s(n, '\0');
  check(clGetDeviceInfo(d, what, n, s.data(), nullptr), "clGetDeviceInfo");
  while (!s.empty() && s.back() == '\0') s.pop_back();
  return s;
}

}  // namespace simfilter::ocl
