// Typed errors; each maps to one exit code of the pbvr command line.
#pragma once
#include <stdexcept>
#include <string>

namespace pbvr {

// Usage or scene error (bad flag, bad scene JSON, unknown key): exit code 2.
struct UsageError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// Input-data error (missing/unreadable mesh, missing array, NaN, bad connectivity): exit code 3.
struct DataError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// No OpenCL platform or device (no ICD installed, or none that $PBVR_OPENCL_PLATFORM names), or the
// device's compiler rejects the kernels: exit code 4.
struct DeviceError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

constexpr int kExitOk = 0;
constexpr int kExitInternal = 1;
constexpr int kExitUsage = 2;
constexpr int kExitData = 3;
constexpr int kExitDevice = 4;

}  // namespace pbvr
