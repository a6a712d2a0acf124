// Typed errors of the library; each maps to one exit code of the pbvr command line. Collective
// calls of the library (pbvr::Renderer) raise them on every rank of the communicator alike, with
// the message of the lowest failing rank (EveryRank() is then true).
#pragma once
#include <stdexcept>
#include <string>

namespace pbvr {

struct Error : std::runtime_error {
  explicit Error(const std::string& what, bool everyRank = false)
      : std::runtime_error(what), everyRank_(everyRank) {}
  // True when every rank of the call's communicator raised this error (a collective failure).
  bool EveryRank() const { return everyRank_; }

 private:
  bool everyRank_;
};

// Usage or scene error (bad flag, bad scene JSON, unknown key, bad option): exit code 2.
struct UsageError : Error {
  using Error::Error;
};

// Input-data error (missing/unreadable mesh, missing array, NaN, bad connectivity, bad mesh view):
// exit code 3.
struct DataError : Error {
  using Error::Error;
};

// No OpenCL platform or device (no ICD installed, or none that the options name), or the device's
// compiler rejects the kernels: exit code 4.
struct DeviceError : Error {
  using Error::Error;
};

// Anything else (a bug, out of memory): exit code 1.
struct InternalError : Error {
  using Error::Error;
};

constexpr int kExitOk = 0;
constexpr int kExitInternal = 1;
constexpr int kExitUsage = 2;
constexpr int kExitData = 3;
constexpr int kExitDevice = 4;

}  // namespace pbvr
