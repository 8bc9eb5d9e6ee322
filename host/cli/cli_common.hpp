// cli_common.hpp: what every subcommand shares: the context (global flags), exit codes,
// quiet-aware logging, the JSON writer for --json, ordered summaries and progress display.
#pragma once
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <memory>
#include <mutex>
#include <simfilter/denoise.hpp>
#include <simfilter/io.hpp>
#include <string>
#include <string_view>
#include <vector>

namespace CLI {
class App;
class Option;
}  // namespace CLI

namespace simfilter::cli {

/// Exit codes of the simfilter command (documented in --help and README).
enum ExitCode : int {
  kExitOk = 0,
  kExitUsage = 2,    ///< bad arguments, UsageError
  kExitIo = 3,       ///< a file could not be read or written, or is malformed (IoError)
  kExitCompute = 4,  ///< the computation or an OpenCL device failed (ComputeError, Cancelled)
};

/// Footer of `simfilter --help` listing the exit codes.
const char* exit_code_help();

/// A 0|1 switch: anything else (CLI11 would read "2" or "yes" as true) is a usage error.
CLI::Option* zero_or_one(CLI::Option* opt);
/// An integer option of at least `min`: "-1" is refused as such (CLI11 would wrap it into an
/// unsigned field's largest value).
CLI::Option* at_least(CLI::Option* opt, long long min);

/// Global flags and the outcome of the subcommand that ran.
struct CliContext {
  bool quiet = false;  ///< -q: no progress, no informational messages
  bool json = false;   ///< --json: a machine-readable summary on stdout
  int exit_code = kExitOk;

  /// Informational message on stderr (not with -q).
  void info(const std::string& msg) const;
  /// Warning on stderr (shown even with -q).
  void warn(const std::string& msg) const;
};

/// Exit code for an exception thrown by a subcommand; prints the error to stderr (and a JSON
/// object {"error": ..., "exit_code": ...} on stdout with --json).
int report_exception(const CliContext& ctx, std::exception_ptr e);

/// Minimal streaming JSON writer: commas and escaping handled, non-finite numbers -> null.
class JsonWriter {
 public:
  JsonWriter& begin_object();
  JsonWriter& end_object();
  JsonWriter& begin_array();
  JsonWriter& end_array();
  JsonWriter& key(std::string_view k);
  JsonWriter& value(std::string_view s);
  JsonWriter& value(const char* s) { return value(std::string_view(s)); }
  JsonWriter& value(const std::string& s) { return value(std::string_view(s)); }
  JsonWriter& value(double v);
  JsonWriter& value(std::int64_t v);
  JsonWriter& value(std::uint64_t v);
  JsonWriter& value(int v) { return value(static_cast<std::int64_t>(v)); }
  JsonWriter& value(unsigned v) { return value(static_cast<std::uint64_t>(v)); }
  JsonWriter& value(bool v);
  JsonWriter& null();
  /// Insert already-serialised JSON as one value.
  JsonWriter& raw(std::string_view json);
  const std::string& str() const { return out_; }

  static std::string escape(std::string_view s);

 private:
  void sep();
  std::string out_;
  std::vector<bool> first_;  ///< per open container: nothing written yet
  bool after_key_ = false;
};

/// An ordered list of labelled values, printed as aligned text lines or one JSON object.
/// `simfilter info` builds one; any command can use it for its --json summary.
class Summary {
 public:
  void add(const std::string& key, const std::string& label, const std::string& text);
  void add(const std::string& key, const std::string& label, double v,
           const std::string& unit = "");
  void add(const std::string& key, const std::string& label, std::uint64_t v);
  /// A value whose text and JSON forms differ (arrays, objects).
  void add_raw(const std::string& key, const std::string& label, const std::string& text,
               const std::string& json);
  void print_text(std::FILE* f) const;
  std::string json() const;

 private:
  struct Item {
    std::string key, label, text, json;
  };
  std::vector<Item> items_;
};

/// Shortest exact text of a double ("0.1", "1e-05"); "nan"/"inf" as such.
std::string fmt_double(double v);
/// A double with a few significant digits, for human reading.
std::string fmt_short(double v, int digits = 6);

/// Progress display on stderr: a bar with stage, percent and ETA when stderr is a terminal,
/// one line per finished stage otherwise, nothing with -q. Safe to call from several threads.
class Progress {
 public:
  explicit Progress(const CliContext& ctx);
  ~Progress();
  /// The callback to hand to the library (never cancels).
  ProgressFn callback();
  void update(const std::string& stage, double fraction);
  /// End the current stage line.
  void finish();

 private:
  void end_stage_locked();
  enum class Mode { Off, Bar, Lines } mode_;
  std::mutex mu_;
  std::string stage_;
  std::chrono::steady_clock::time_point run_start_, stage_start_, last_draw_;
  bool started_ = false;
  bool drawn_ = false;
};

/// Helpers for subcommands that read and write clouds.
Format parse_format_option(const std::string& name, const char* what);
/// Print what a write could not keep (one warning line each).
void print_dropped(const CliContext& ctx, const WriteReport& rep);

}  // namespace simfilter::cli
