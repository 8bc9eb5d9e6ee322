// cli_common.cpp: shared CLI helpers (exit codes, logging, JSON, summaries, progress).
#include "cli/cli_common.hpp"

#include <unistd.h>

#include <CLI/CLI.hpp>
#include <charconv>
#include <cmath>
#include <cstring>
#include <new>
#include <simfilter/error.hpp>

namespace simfilter::cli {

const char* exit_code_help() {
  return "Exit codes: 0 success, 2 usage error (bad arguments), 3 input/output error (unreadable, "
         "malformed or unwritable file), 4 compute or device error.";
}

CLI::Option* zero_or_one(CLI::Option* opt) {
  return opt->check(CLI::IsMember({"0", "1"}));
}

CLI::Option* at_least(CLI::Option* opt, long long min) {
  return opt->check(CLI::Validator(
      [min](std::string& v) {
        long long x = 0;
        const auto r = std::from_chars(v.data(), v.data() + v.size(), x);
        // Not an integer: the option's own conversion reports it.
        if (r.ec != std::errc() || r.ptr != v.data() + v.size()) return std::string();
        return x < min ? "must be >= " + std::to_string(min) + ", not " + v : std::string();
      },
      ">= " + std::to_string(min)));
}

void CliContext::info(const std::string& msg) const {
  if (!quiet) std::fprintf(stderr, "%s\n", msg.c_str());
}

void CliContext::warn(const std::string& msg) const {
  std::fprintf(stderr, "simfilter: warning: %s\n", msg.c_str());
}

int report_exception(const CliContext& ctx, std::exception_ptr e) {
  int code = kExitCompute;
  std::string msg;
  try {
    std::rethrow_exception(e);
  } catch (const UsageError& ex) {
    code = kExitUsage;
    msg = ex.what();
  } catch (const IoError& ex) {
    code = kExitIo;
    msg = ex.what();
  } catch (const ComputeError& ex) {
    code = kExitCompute;
    msg = ex.what();
  } catch (const CLI::ParseError& ex) {
    code = kExitUsage;
    msg = ex.what();
  } catch (const std::bad_alloc&) {
    code = kExitCompute;
    msg = "out of memory";
  } catch (const std::exception& ex) {
    code = kExitCompute;
    msg = std::string("internal error: ") + ex.what();
  }
  std::fprintf(stderr, "simfilter: error: %s\n", msg.c_str());
  if (ctx.json) {
    JsonWriter j;
    j.begin_object().key("error").value(msg).key("exit_code").value(code).end_object();
    std::printf("%s\n", j.str().c_str());
  }
  return code;
}

// ---- JSON ----------------------------------------------------------------------------------

std::string JsonWriter::escape(std::string_view s) {
  std::string o = "\"";
  for (char ch : s) {
    const auto u = static_cast<unsigned char>(ch);
    switch (ch) {
      case '"':
        o += "\\\"";
        break;
      case '\\':
        o += "\\\\";
        break;
      case '\n':
        o += "\\n";
        break;
      case '\r':
        o += "\\r";
        break;
      case '\t':
        o += "\\t";
        break;
      default:
        if (u < 0x20) {
          char buf[8];
          std::snprintf(buf, sizeof buf, "\\u%04x", u);
          o += buf;
        } else {
          o += ch;
        }
    }
  }
  return o + "\"";
}

void JsonWriter::sep() {
  if (after_key_) {
    after_key_ = false;
    return;
  }
  if (!first_.empty()) {
    if (!first_.back()) out_ += ',';
    first_.back() = false;
  }
}

JsonWriter& JsonWriter::begin_object() {
  sep();
  out_ += '{';
  first_.push_back(true);
  return *this;
}
JsonWriter& JsonWriter::end_object() {
  out_ += '}';
  first_.pop_back();
  return *this;
}
JsonWriter& JsonWriter::begin_array() {
  sep();
  out_ += '[';
  first_.push_back(true);
  return *this;
}
JsonWriter& JsonWriter::end_array() {
  out_ += ']';
  first_.pop_back();
  return *this;
}
JsonWriter& JsonWriter::key(std::string_view k) {
  sep();
  out_ += escape(k);
  out_ += ':';
  after_key_ = true;
  return *this;
}
JsonWriter& JsonWriter::value(std::string_view s) {
  sep();
  out_ += escape(s);
  return *this;
}
JsonWriter& JsonWriter::value(double v) {
  sep();
  if (!std::isfinite(v)) {
    out_ += "null";
    return *this;
  }
  out_ += fmt_double(v);
  return *this;
}
JsonWriter& JsonWriter::value(std::int64_t v) {
  sep();
  out_ += std::to_string(v);
  return *this;
}
JsonWriter& JsonWriter::value(std::uint64_t v) {
  sep();
  out_ += std::to_string(v);
  return *this;
}
JsonWriter& JsonWriter::value(bool v) {
  sep();
  out_ += v ? "true" : "false";
  return *this;
}
JsonWriter& JsonWriter::null() {
  sep();
  out_ += "null";
  return *this;
}
JsonWriter& JsonWriter::raw(std::string_view json) {
  sep();
  out_ += json;
  return *this;
}

// ---- Summary -------------------------------------------------------------------------------

std::string fmt_double(double v) {
  if (std::isnan(v)) return "nan";
  char buf[64];
  auto r = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, r.ptr);
}

std::string fmt_short(double v, int digits) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*g", digits, v);
  return buf;
}

void Summary::add(const std::string& key, const std::string& label, const std::string& text) {
  items_.push_back({key, label, text, JsonWriter::escape(text)});
}

void Summary::add(const std::string& key, const std::string& label, double v,
                  const std::string& unit) {
  JsonWriter j;
  j.value(v);
  items_.push_back({key, label, fmt_short(v, 9) + (unit.empty() ? "" : " " + unit), j.str()});
}

void Summary::add(const std::string& key, const std::string& label, std::uint64_t v) {
  items_.push_back({key, label, std::to_string(v), std::to_string(v)});
}

void Summary::add_raw(const std::string& key, const std::string& label, const std::string& text,
                      const std::string& json) {
  items_.push_back({key, label, text, json});
}

void Summary::print_text(std::FILE* f) const {
  std::size_t w = 0;
  for (const auto& it : items_) w = std::max(w, it.label.size());
  for (const auto& it : items_) {
    // Multi-line values are indented under their label.
    std::string text = it.text;
    std::string pad(w + 2, ' ');
    for (std::size_t p = 0; (p = text.find('\n', p)) != std::string::npos; p += pad.size() + 1)
      text.insert(p + 1, pad);
    std::fprintf(f, "%-*s  %s\n", static_cast<int>(w), it.label.c_str(), text.c_str());
  }
}

std::string Summary::json() const {
  JsonWriter j;
  j.begin_object();
  for (const auto& it : items_) j.key(it.key).raw(it.json);
  j.end_object();
  return j.str();
}

// ---- Progress ------------------------------------------------------------------------------

Progress::Progress(const CliContext& ctx)
    : mode_(ctx.quiet ? Mode::Off : (isatty(STDERR_FILENO) ? Mode::Bar : Mode::Lines)) {}

Progress::~Progress() {
  finish();
}

ProgressFn Progress::callback() {
  return [this](const std::string& stage, double fraction) {
    update(stage, fraction);
    return true;
  };
}

void Progress::end_stage_locked() {
  if (stage_.empty()) return;
  const double s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - stage_start_).count();
  if (mode_ == Mode::Bar) {
    std::fprintf(stderr, "\r\033[K%-20s done in %.2f s\n", stage_.c_str(), s);
  } else if (mode_ == Mode::Lines) {
    std::fprintf(stderr, "%s: done in %.2f s\n", stage_.c_str(), s);
  }
  std::fflush(stderr);
  stage_.clear();
  drawn_ = false;
}

void Progress::update(const std::string& stage, double fraction) {
  if (mode_ == Mode::Off) return;
  std::lock_guard<std::mutex> lock(mu_);
  const auto now = std::chrono::steady_clock::now();
  if (!started_) {
    started_ = true;
    run_start_ = now;
  }
  if (stage != stage_) {
    end_stage_locked();
    stage_ = stage;
    stage_start_ = now;
    last_draw_ = now - std::chrono::seconds(1);
  }
  if (mode_ != Mode::Bar) return;
  // Redraw at most ten times a second.
  if (now - last_draw_ < std::chrono::milliseconds(100) && fraction < 1.0) return;
  last_draw_ = now;
  const double f = std::min(1.0, std::max(0.0, fraction));
  // The fraction is of the whole run, so the ETA extrapolates the run's elapsed time.
  const double el = std::chrono::duration<double>(now - run_start_).count();
  char eta[32] = "";
  if (f > 0.01 && f < 1.0) std::snprintf(eta, sizeof eta, " ETA %.0f s", el * (1.0 - f) / f);
  const int width = 30, fill = static_cast<int>(f * width);
  std::string bar(static_cast<std::size_t>(fill), '#');
  bar.append(static_cast<std::size_t>(width - fill), '.');
  std::fprintf(stderr, "\r\033[K%-20s [%s] %3.0f%%%s", stage_.c_str(), bar.c_str(), f * 100.0, eta);
  std::fflush(stderr);
  drawn_ = true;
}

void Progress::finish() {
  if (mode_ == Mode::Off) return;
  std::lock_guard<std::mutex> lock(mu_);
  end_stage_locked();
}

Format parse_format_option(const std::string& name, const char* what) {
  if (name.empty()) return Format::Unknown;
  const Format f = format_from_name(name);
  if (f == Format::Unknown)
    throw UsageError(std::string("unknown ") + what + " '" + name +
                     "' (ply, xyz, pcd, las, off, obj)");
  return f;
}

void print_dropped(const CliContext& ctx, const WriteReport& rep) {
  for (const auto& d : rep.dropped) ctx.warn("not kept by the output format: " + d);
}

}  // namespace simfilter::cli
