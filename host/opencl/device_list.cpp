// device_list.cpp: formats the OpenCL device list for people (text) and scripts (JSON).
#include "opencl/device_list.hpp"

#include <cstdio>
#include <sstream>

namespace simfilter::ocl {

namespace {

std::string json_escape(const std::string& s) {
  std::string out;
  for (char c : s) {
    switch (c) {
      case '"':
        out += "\\\"";
        break;
      case '\\':
        out += "\\\\";
        break;
      case '\n':
        out += "\\n";
        break;
      case '\t':
        out += "\\t";
        break;
      default:
        if (static_cast<unsigned char>(c) < 0x20) {
          char buf[8];
          std::snprintf(buf, sizeof buf, "\\u%04x", c);
          out += buf;
        } else {
          out += c;
        }
    }
  }
  return out;
}

std::string q(const std::string& s) {
  return "\"" + json_escape(s) + "\"";
}

std::string mib(cl_ulong bytes) {
  return std::to_string(bytes >> 20) + " MiB";
}

}  // namespace

std::string format_devices_text(const std::vector<DeviceInfo>& devices) {
  std::ostringstream out;
  if (devices.empty()) {
    out << "no OpenCL platform or device found\n";
    return out.str();
  }
  int platform = -1;
  for (const auto& d : devices) {
    if (d.platform != platform) {
      platform = d.platform;
      out << "platform " << d.platform << ": " << d.platform_name << " (" << d.platform_version
          << ")\n";
    }
    out << "  " << d.selector() << "  " << d.name << "  [" << d.type << ", " << d.compute_units
        << " compute units, " << mib(d.global_mem) << " global, max alloc " << mib(d.max_alloc)
        << ", " << d.version << "]\n";
  }
  return out.str();
}

std::string format_devices_json(const std::vector<DeviceInfo>& devices,
                                const std::string& selected) {
  std::ostringstream out;
  out << "{\"platforms\": [";
  int platform = -1;
  bool first_dev = true;
  for (const auto& d : devices) {
    if (d.platform != platform) {
      if (platform >= 0) out << "]}, ";
      platform = d.platform;
      out << "{\"index\": " << d.platform << ", \"name\": " << q(d.platform_name)
          << ", \"vendor\": " << q(d.platform_vendor) << ", \"version\": " << q(d.platform_version)
          << ", \"devices\": [";
      first_dev = true;
    }
    if (!first_dev) out << ", ";
    first_dev = false;
    out << "{\"selector\": " << q(d.selector()) << ", \"index\": " << d.index
        << ", \"name\": " << q(d.name) << ", \"vendor\": " << q(d.vendor)
        << ", \"type\": " << q(d.type) << ", \"version\": " << q(d.version)
        << ", \"driver_version\": " << q(d.driver_version)
        << ", \"compute_units\": " << d.compute_units << ", \"global_mem_bytes\": " << d.global_mem
        << ", \"max_alloc_bytes\": " << d.max_alloc << ", \"local_mem_bytes\": " << d.local_mem
        << ", \"max_work_group_size\": " << d.max_work_group << "}";
  }
  if (platform >= 0) out << "]}";
  out << "], \"selected\": " << (selected.empty() ? std::string("null") : q(selected)) << "}\n";
  return out.str();
}

}  // namespace simfilter::ocl
