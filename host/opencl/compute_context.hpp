// compute_context.hpp: the public simfilter::ComputeContext is an opened OpenCL context.
#pragma once
#include <memory>
#include <simfilter/denoise.hpp>

#include "opencl/context.hpp"

namespace simfilter {

class ComputeContext {
 public:
  explicit ComputeContext(std::shared_ptr<ocl::Context> c) : cl(std::move(c)) {}
  std::shared_ptr<ocl::Context> cl;
};

}  // namespace simfilter
