#include "node/device/ClDevice.h"

#include <cstdlib>
#include <initializer_list>
#include <optional>
#include <stdexcept>
#include <vector>

#include "pbvr/Error.hpp"
#include "node/device/KernelBinaryCache.h"

namespace pbvr {

extern const char* const kKernelSource;

namespace {

// The platform name wanted: the selection's, else $PBVR_OPENCL_PLATFORM; nullptr: any.
const char* WantedPlatform(const DeviceSelection& s) {
  return !s.platform.empty() ? s.platform.c_str() : std::getenv("PBVR_OPENCL_PLATFORM");
}

cl::Device PickDevice(const DeviceSelection& selection, std::string& description) {
  const char* want = WantedPlatform(selection);
  auto wanted = [&](const cl::Platform& p) { return !want || p.getInfo<CL_PLATFORM_NAME>().find(want) != std::string::npos; };
  std::vector<cl::Platform> platforms;
  try {
    cl::Platform::get(&platforms);
  } catch (const cl::Error& e) {  // the ICD loader found no vendor library (CL_PLATFORM_NOT_FOUND_KHR)
    throw DeviceError("no OpenCL platform found (clGetPlatformIDs: error " + std::to_string(e.err()) +
                      "): install pocl-opencl-icd or a vendor's ICD");
  }
  for (cl_device_type type : {cl_device_type(CL_DEVICE_TYPE_GPU), cl_device_type(CL_DEVICE_TYPE_ALL)}) {
    for (auto& p : platforms) {
      if (!wanted(p)) continue;
      std::vector<cl::Device> devices;
      try { p.getDevices(type, &devices); } catch (const cl::Error&) { continue; }
      if (devices.empty()) continue;
      description = p.getInfo<CL_PLATFORM_NAME>() + " / " + devices[0].getInfo<CL_DEVICE_NAME>();
      return devices[0];
    }
  }
  throw DeviceError(want ? std::string("no OpenCL device on a platform named like '") + want + "'"
                         : std::string("no OpenCL device found (is pocl-opencl-icd installed?)"));
}

// $NAME as one of `allowed`, or 0 when unset.
uint32_t KernelOverride(const char* name, std::initializer_list<uint32_t> allowed) {
  const char* env = std::getenv(name);
  if (!env) return 0;
  std::string list;
  for (uint32_t a : allowed) {
    if (std::to_string(a) == env) return a;
    list += (list.empty() ? "" : ", ") + std::to_string(a);
  }
  throw UsageError(std::string(name) + " must be one of " + list + ", not '" + env + "'");
}

// PBVR_LANES for the device, or $PBVR_KERNEL_LANES.
uint32_t KernelLanes(const cl::Device& device) {
  if (uint32_t v = KernelOverride("PBVR_KERNEL_LANES", {8, 16})) return v;
  const bool cpu = device.getInfo<CL_DEVICE_TYPE>() & CL_DEVICE_TYPE_CPU;
  return cpu && device.getInfo<CL_DEVICE_NATIVE_VECTOR_WIDTH_FLOAT>() >= 16 ? 16u : 8u;
}

// PBVR_ITEMS_PER_WORK for the device, or $PBVR_KERNEL_ITEMS.
uint32_t KernelItemsPerWorkItem(const cl::Device& device) {
  if (uint32_t v = KernelOverride("PBVR_KERNEL_ITEMS", {1, 16})) return v;
  return device.getInfo<CL_DEVICE_TYPE>() & CL_DEVICE_TYPE_CPU ? kCpuItemsPerWorkItem : 1u;
}

// What the binary depends on besides source and options: platform, device and driver versions.
std::string DeviceStamp(const ClDevice& d) {
  const cl::Platform platform(d.device.getInfo<CL_DEVICE_PLATFORM>());
  return d.description + " | " + platform.getInfo<CL_PLATFORM_VERSION>() + " | " +
         d.device.getInfo<CL_DEVICE_VERSION>() + " | " + d.device.getInfo<CL_DRIVER_VERSION>();
}

}  // namespace

std::string FirstBuildError(const std::string& log) {
  const size_t at = log.find("error");
  if (at == std::string::npos) return log.empty() ? "(empty build log)" : log.substr(0, log.find('\n'));
  const size_t newline = log.rfind('\n', at), start = newline == std::string::npos ? 0 : newline + 1;
  return log.substr(start, log.find('\n', at) - start);
}

namespace {

cl::Program BuildFromSource(const ClDevice& d, const std::string& source, const std::string& options) {
  cl::Program program(d.context, source);
  try {
    program.build({d.device}, options.c_str());
  } catch (const cl::BuildError& e) {
    std::string log;
    for (auto& l : e.getBuildLog()) log += l.second;
    throw DeviceError("OpenCL kernel build failed on " + d.description + ": " + FirstBuildError(log));
  }
  return program;
}

// The particle program from the binary cache (node/device/KernelBinaryCache.h) when it holds this source,
// options and device, else built from source and stored. Used with PoCL, where it was measured.
cl::Program BuildProgram(ClDevice& d, const std::string& options, bool useCache) {
  const std::string source(kKernelSource);
  const std::optional<std::string> dir = useCache ? KernelCacheDir() : std::nullopt;
  if (!dir) return BuildFromSource(d, source, options);
  const std::string key = KernelCacheKey(source, options, DeviceStamp(d));
  if (std::optional<KernelBinary> binary = LoadKernelBinary(*dir, key)) {
    try {
      cl::Program program(d.context, {d.device}, cl::Program::Binaries{*binary});
      program.build({d.device}, options.c_str());
      d.programFromCache = true;
      return program;
    } catch (const cl::Error&) {  // a binary the runtime refuses: build from source and replace it
    }
  }
  cl::Program program = BuildFromSource(d, source, options);
  StoreKernelBinary(*dir, key, program.getInfo<CL_PROGRAM_BINARIES>().at(0));
  return program;
}

}  // namespace

ClDevice OpenClDevice(const DeviceSelection& selection) {
  ClDevice d;
  if (selection.context || selection.device) {
    if (!selection.context || !selection.device)
      throw UsageError("device: give both an OpenCL context and one of its devices, or neither");
    try {
      d.context = cl::Context(selection.context, true);
      d.device = cl::Device(selection.device, true);
      const cl::Platform platform(d.device.getInfo<CL_DEVICE_PLATFORM>());
      d.description = platform.getInfo<CL_PLATFORM_NAME>() + " / " + d.device.getInfo<CL_DEVICE_NAME>();
    } catch (const cl::Error& e) {
      throw DeviceError("the OpenCL context or device given is not valid (" + std::string(e.what()) + ": error " +
                        std::to_string(e.err()) + ")");
    }
  } else {
    d.device = PickDevice(selection, d.description);
    d.context = cl::Context(d.device);
  }
  d.queue = cl::CommandQueue(d.context, d.device);
  std::string options = std::string("-I ") + RANDOM123_INC + " -cl-std=CL1.2";
  const bool pocl = d.description.find("Portable Computing Language") != std::string::npos;
  // PoCL's prefetch() is empty; clang's builtin becomes a real cache prefetch on CPUs. PoCL's
  // compiler is clang, so its bit builtins are there too.
  if (pocl) options += " -DPBVR_CLANG_PREFETCH -DPBVR_CLANG_BUILTINS";
  // PoCL on one CPU thread runs the work items one after another (the kernel's calls keep it from
  // vectorising across them), so the depth test needs no atomic. Other CPU runtimes may run work
  // items in SIMD lanes, where two lanes could hit one slot: they keep the atomic.
  if (pocl && d.device.getInfo<CL_DEVICE_TYPE>() == CL_DEVICE_TYPE_CPU &&
      d.device.getInfo<CL_DEVICE_MAX_COMPUTE_UNITS>() == 1)
    options += " -DPBVR_SINGLE_WRITER";
  d.itemsPerWorkItem = KernelItemsPerWorkItem(d.device);
  options += " -DPBVR_ITEMS_PER_WORK=" + std::to_string(d.itemsPerWorkItem);
  d.lanes = KernelLanes(d.device);
  options += " -DPBVR_LANES=" + std::to_string(d.lanes);
  d.program = BuildProgram(d, options, pocl);
  d.buildOptions = options;
  return d;
}

const cl::Program& ColourFieldProgram(ClDevice& d, bool cellData) {
  cl::Program& p = d.colourFieldProgram[cellData ? 1 : 0];
  if (p()) return p;
  const bool pocl = d.description.find("Portable Computing Language") != std::string::npos;
  const bool fromCache = d.programFromCache;
  p = BuildProgram(d, d.buildOptions + " -DPBVR_COLOR_FIELD -DPBVR_COLOR_CELLS=" + (cellData ? "1" : "0"), pocl);
  d.programFromCache = fromCache;  // that flag reports the main program
  return p;
}

void LoadOpenClRuntime() {
  cl_uint count = 0;
  clGetPlatformIDs(0, nullptr, &count);
}

}  // namespace pbvr
