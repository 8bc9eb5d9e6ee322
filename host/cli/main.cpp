// main.cpp: the simfilter command line; each subcommand lives in its own cmd_*.cpp.
#include <CLI/CLI.hpp>
#include <cstdio>
#if defined(__GLIBC__)
#include <malloc.h>
#endif

#include "cli/commands.hpp"

int main(int argc, char** argv) {
#if defined(__GLIBC__)
  // A fixed threshold keeps every per-point array (>= 1 MiB) in its own mapping, returned to
  // the system when freed. glibc's default raises the threshold on the first such free, after
  // which arrays under 32 MiB (5e6 floats) stay in the heap and the peak grows with
  // fragmentation (5e6 points: peak RSS 1407 -> 1298 MiB).
  mallopt(M_MMAP_THRESHOLD, 1 << 20);
#endif
  using namespace simfilter::cli;
  CliContext ctx;
  CLI::App app{"simfilter: similarity-based point-cloud denoising (Digne 2012)"};
  app.set_version_flag("--version", SIMFILTER_VERSION);
  app.add_flag("-q,--quiet", ctx.quiet, "No progress or informational messages on stderr");
  app.add_flag("--json", ctx.json, "Print a machine-readable JSON summary on stdout");
  app.footer(exit_code_help());
  app.require_subcommand(1);
  app.fallthrough();  // global flags may also follow the subcommand

  // One line per subcommand (see commands.hpp).
  register_info(app, ctx);
  register_convert(app, ctx);
  register_denoise(app, ctx);
  register_devices(app, ctx);
  register_smooth(app, ctx);
  register_bilateral(app, ctx);
  register_similarity(app, ctx);

  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    app.exit(e);
    return kExitUsage;
  } catch (...) {
    return report_exception(ctx, std::current_exception());
  }
  return ctx.exit_code;
}
