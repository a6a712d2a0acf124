// Built OpenCL program binaries kept on disk, so that a rank's start-up loads the particle program
// instead of handing its source to the compiler again. PoCL's own cache still runs clang's
// preprocessor over the source and the Random123 headers on every build; a binary loads several
// times faster (docs/performance.md, Start-up).
//
// Where: $PBVR_KERNEL_CACHE (a directory; "0" turns the cache off), else $XDG_CACHE_HOME/pbvr, else
// $HOME/.cache/pbvr. An entry is keyed by everything that shapes the binary: the source, the build
// options, the platform, device and driver versions, and the Random123 headers' sizes and times.
// The file repeats its key and carries the binary's size and checksum; a file that does not match
// is ignored (and replaced), so a stale or damaged entry costs a source build, never a wrong kernel.
// Writes go to a temporary file renamed into place: ranks sharing the directory never see half a file.
// Every failure of the cache itself is silent: it is an optimisation.
#pragma once
#include <optional>
#include <string>
#include <vector>

namespace pbvr {

using KernelBinary = std::vector<unsigned char>;

// The cache directory, or nullopt when the cache is off or no directory is known.
std::optional<std::string> KernelCacheDir();

// One line naming what the binary depends on (source digest, options, device, versions, headers).
std::string KernelCacheKey(const std::string& source, const std::string& options, const std::string& device);

// The binary stored under `key` in `dir`, when there is one and it is whole.
std::optional<KernelBinary> LoadKernelBinary(const std::string& dir, const std::string& key);

// Stores `binary` under `key` in `dir` (created if needed); failures are ignored.
void StoreKernelBinary(const std::string& dir, const std::string& key, const KernelBinary& binary);

}  // namespace pbvr
