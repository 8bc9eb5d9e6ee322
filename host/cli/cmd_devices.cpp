// cmd_devices.cpp: `simfilter devices`: the OpenCL platforms and devices, and which one a run
// would use.
#include <CLI/CLI.hpp>
#include <cstdio>
#include <cstdlib>
#include <simfilter/error.hpp>

#include "cli/commands.hpp"
#ifdef SIMFILTER_HAVE_OPENCL
#include "opencl/context.hpp"
#include "opencl/device_list.hpp"
#endif

namespace simfilter::cli {

namespace {

void run_devices(const std::string& device, CliContext& ctx) {
#ifdef SIMFILTER_HAVE_OPENCL
  const std::vector<ocl::DeviceInfo> devices = ocl::list_devices();
  // The device a run would pick with this selector (or SIMFILTER_DEVICE, or the default).
  std::string chosen;
  if (!devices.empty()) chosen = ocl::select_device(device).selector();
  if (ctx.json) {
    std::fputs(ocl::format_devices_json(devices, chosen).c_str(), stdout);
    return;
  }
  std::fputs(ocl::format_devices_text(devices).c_str(), stdout);
  if (!chosen.empty()) std::printf("selected: %s\n", chosen.c_str());
#else
  (void)device;
  if (ctx.json)
    std::fputs("{\"platforms\": [], \"selected\": null}\n", stdout);
  else
    std::fputs("this build of simfilter has no OpenCL backend\n", stdout);
#endif
}

}  // namespace

void register_devices(CLI::App& app, CliContext& ctx) {
  auto* sub = app.add_subcommand("devices", "List OpenCL platforms and devices");
  auto device = std::make_shared<std::string>();
  sub->add_option("--device", *device,
                  "Show which device this selector picks: \"P:D\" index or a name substring "
                  "(default: SIMFILTER_DEVICE, else the first GPU, else the first device)");
  sub->callback([device, &ctx] { run_devices(*device, ctx); });
}

}  // namespace simfilter::cli
