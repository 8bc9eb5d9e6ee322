// simfilter/error.hpp: the exceptions the library throws; the CLI maps each to an exit code.
#pragma once
#include <cstdint>
#include <stdexcept>
#include <string>

namespace simfilter {

/// Base of every exception the library throws.
class Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Bad parameters given by the caller (CLI exit code 2).
class UsageError : public Error {
 public:
  using Error::Error;
};

/// A file could not be read or written, or its content is malformed (CLI exit code 3).
/// what() names the file, the line or byte offset where known, and the problem.
class IoError : public Error {
 public:
  IoError(const std::string& file, const std::string& message)
      : Error(file + ": " + message), file_(file) {}
  const std::string& file() const { return file_; }

 private:
  std::string file_;
};

/// The computation or an OpenCL device failed (CLI exit code 4).
class ComputeError : public Error {
 public:
  using Error::Error;
};

/// The run was cancelled through a progress callback (CLI exit code 4).
class Cancelled : public ComputeError {
 public:
  Cancelled() : ComputeError("cancelled") {}
};

}  // namespace simfilter
