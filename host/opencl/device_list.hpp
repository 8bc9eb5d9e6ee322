// device_list.hpp: the text and JSON listings of `simfilter devices`.
#pragma once
#include <string>
#include <vector>

#include "opencl/context.hpp"

namespace simfilter::ocl {

/// One block per platform, one line per device with its selector ("0:1"), type and memory.
std::string format_devices_text(const std::vector<DeviceInfo>& devices);
/// {"platforms": [{"index", "name", "vendor", "version", "devices": [...]}], "selected": "P:D"}
/// ("selected": null when selected is empty).
std::string format_devices_json(const std::vector<DeviceInfo>& devices,
                                const std::string& selected = "");

}  // namespace simfilter::ocl
