// The OpenCL device and the built particle program (PoCL on CPUs; any ICD on GPU clusters).
#pragma once
#include <cstdint>
#include <string>

#include <CL/opencl.hpp>

namespace pbvr {

struct ClDevice {
  cl::Context context;
  cl::Device device;
  cl::CommandQueue queue;
  cl::Program program;
  std::string description;  // "platform / device"
  // Plan entries per GenerateProject work item: kCpuItemsPerWorkItem on CPU devices, where a
  // thread runs a group's items in turn and an item's pending depth tests and prefetches then
  // overlap the next entry; 1 elsewhere. $PBVR_KERNEL_ITEMS (1 or 16) overrides.
  uint32_t itemsPerWorkItem = 1;
  // Candidates per vector batch in GenerateProject (PBVR_LANES): 16 on CPU devices with 16-float
  // vectors (AVX-512), else 8; $PBVR_KERNEL_LANES (8 or 16) overrides. The image is the same.
  uint32_t lanes = 8;
  // The program came from pbvr's binary cache (node/device/KernelBinaryCache.h), not from source.
  bool programFromCache = false;
  std::string buildOptions;  // of `program`
  // The colour-field variants (kernels/ColourField.h), built at first use: [0] point, [1] cell data.
  cl::Program colourFieldProgram[2];
};

constexpr uint32_t kCpuItemsPerWorkItem = 16;

// Which device to open: the caller's own context and device (both or neither; retained), else
// the first device of the first platform whose name contains `platform` (or $PBVR_OPENCL_PLATFORM
// when `platform` is empty; any platform when both are; GPUs before CPUs).
struct DeviceSelection {
  std::string platform;
  cl_context context = nullptr;
  cl_device_id device = nullptr;
};

// Opens the selected device and builds the embedded kernels: on PoCL from pbvr's binary cache
// when it holds them (node/device/KernelBinaryCache.h), else from source; PoCL's own kernel cache stays on.
// Throws DeviceError when there is no platform or device, or when the kernels do not build (with
// the build log's first error, FirstBuildError).
ClDevice OpenClDevice(const DeviceSelection& selection = {});

// The program that colours particles from a second array given per point or per cell (built once).
const cl::Program& ColourFieldProgram(ClDevice& d, bool cellData);

// The first line of an OpenCL build log that names an error (else its first line): errors are one line.
std::string FirstBuildError(const std::string& log);

// Loads the OpenCL runtime: the ICD loader reads its vendor list and loads each library (PoCL brings
// LLVM, which takes a while). It starts no thread, so it may run before MPI_Init; OpenClDevice() then
// finds it loaded. Errors are ignored here and reported by OpenClDevice().
void LoadOpenClRuntime();

constexpr size_t kWorkGroupSize = 64;  // fixed: PoCL compiles one specialisation per local size

inline size_t RoundUpToGroup(size_t n) { return (n + kWorkGroupSize - 1) / kWorkGroupSize * kWorkGroupSize; }

}  // namespace pbvr
