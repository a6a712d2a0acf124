#include "node/ClDevice.h"

#include <cstdlib>
#include <stdexcept>
#include <vector>

#include "node/Error.h"

namespace pbvr {

extern const char* const kKernelSource;

namespace {

bool Wanted(const cl::Platform& p) {
  const char* want = std::getenv("PBVR_OPENCL_PLATFORM");
  return !want || p.getInfo<CL_PLATFORM_NAME>().find(want) != std::string::npos;
}

cl::Device PickDevice(std::string& description) {
  std::vector<cl::Platform> platforms;
  cl::Platform::get(&platforms);
  for (cl_device_type type : {cl_device_type(CL_DEVICE_TYPE_GPU), cl_device_type(CL_DEVICE_TYPE_ALL)}) {
    for (auto& p : platforms) {
      if (!Wanted(p)) continue;
      std::vector<cl::Device> devices;
      try { p.getDevices(type, &devices); } catch (const cl::Error&) { continue; }
      if (devices.empty()) continue;
      description = p.getInfo<CL_PLATFORM_NAME>() + " / " + devices[0].getInfo<CL_DEVICE_NAME>();
      return devices[0];
    }
  }
  throw std::runtime_error("no OpenCL device found (is pocl-opencl-icd installed?)");
}

// PBVR_LANES for the device, or $PBVR_KERNEL_LANES.
uint32_t KernelLanes(const cl::Device& device) {
  if (const char* env = std::getenv("PBVR_KERNEL_LANES")) {
    const std::string v = env;
    if (v == "8" || v == "16") return uint32_t(std::stoi(v));
    throw UsageError("PBVR_KERNEL_LANES must be 8 or 16, not '" + v + "'");
  }
  const bool cpu = device.getInfo<CL_DEVICE_TYPE>() & CL_DEVICE_TYPE_CPU;
  return cpu && device.getInfo<CL_DEVICE_NATIVE_VECTOR_WIDTH_FLOAT>() >= 16 ? 16u : 8u;
}

}  // namespace

ClDevice OpenClDevice() {
  ClDevice d;
  d.device = PickDevice(d.description);
  d.context = cl::Context(d.device);
  d.queue = cl::CommandQueue(d.context, d.device);
  d.program = cl::Program(d.context, std::string(kKernelSource));
  std::string options = std::string("-I ") + RANDOM123_INC + " -cl-std=CL1.2";
  const bool pocl = d.description.find("Portable Computing Language") != std::string::npos;
  // PoCL's prefetch() is empty; clang's builtin becomes a real cache prefetch on CPUs.
  if (pocl) options += " -DPBVR_CLANG_PREFETCH";
  // PoCL on one CPU thread runs the work items one after another (the kernel's calls keep it from
  // vectorising across them), so the depth test needs no atomic. Other CPU runtimes may run work
  // items in SIMD lanes, where two lanes could hit one slot: they keep the atomic.
  if (pocl && d.device.getInfo<CL_DEVICE_TYPE>() == CL_DEVICE_TYPE_CPU &&
      d.device.getInfo<CL_DEVICE_MAX_COMPUTE_UNITS>() == 1)
    options += " -DPBVR_SINGLE_WRITER";
  if (d.device.getInfo<CL_DEVICE_TYPE>() & CL_DEVICE_TYPE_CPU) d.itemsPerWorkItem = kCpuItemsPerWorkItem;
  options += " -DPBVR_ITEMS_PER_WORK=" + std::to_string(d.itemsPerWorkItem);
  d.lanes = KernelLanes(d.device);
  options += " -DPBVR_LANES=" + std::to_string(d.lanes);
  try {
    d.program.build({d.device}, options.c_str());
  } catch (const cl::BuildError& e) {
    std::string log;
    for (auto& l : e.getBuildLog()) log += l.second;
    throw std::runtime_error("OpenCL kernel build failed on " + d.description + ":\n" + log);
  }
  return d;
}

}  // namespace pbvr
