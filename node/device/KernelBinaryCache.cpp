#include "node/device/KernelBinaryCache.h"

#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>

namespace pbvr {
namespace {

namespace fs = std::filesystem;

constexpr const char* kMagic = "pbvr-kernel-binary 1";

// FNV-1a, 64 bits: a digest for file names and checksums, not for security.
uint64_t Fnv1a(const void* data, size_t n, uint64_t h = 0xcbf29ce484222325ull) {
  const auto* p = static_cast<const unsigned char*>(data);
  for (size_t i = 0; i < n; ++i) h = (h ^ p[i]) * 0x100000001b3ull;
  return h;
}

std::string Hex(uint64_t v) {
  char s[17];
  std::snprintf(s, sizeof s, "%016llx", static_cast<unsigned long long>(v));
  return s;
}

// Sizes and modification times of the Random123 headers the kernel includes from the system.
std::string Random123Stamp() {
  std::string stamp;
  std::error_code ec;
  for (const char* sub : {"Random123", "Random123/features"}) {
    for (fs::directory_iterator it(fs::path(RANDOM123_INC) / sub, ec), end; !ec && it != end; it.increment(ec)) {
      if (!it->is_regular_file(ec)) continue;
      const auto t = fs::last_write_time(it->path(), ec).time_since_epoch().count();
      stamp += it->path().filename().string() + ":" + std::to_string(it->file_size(ec)) + ":" + std::to_string(t) + ",";
    }
  }
  return Hex(Fnv1a(stamp.data(), stamp.size()));
}

fs::path EntryPath(const std::string& dir, const std::string& key) {
  return fs::path(dir) / ("GenerateProject-" + Hex(Fnv1a(key.data(), key.size())) + ".bin");
}

std::string Header(const std::string& key, const KernelBinary& binary) {
  return std::string(kMagic) + "\n" + key + "\n" + std::to_string(binary.size()) + " " +
         Hex(Fnv1a(binary.data(), binary.size())) + "\n";
}

}  // namespace

std::optional<std::string> KernelCacheDir() {
  if (const char* dir = std::getenv("PBVR_KERNEL_CACHE")) {
    if (std::string(dir) == "0" || !*dir) return std::nullopt;
    return std::string(dir);
  }
  if (const char* xdg = std::getenv("XDG_CACHE_HOME"); xdg && *xdg) return std::string(xdg) + "/pbvr";
  if (const char* home = std::getenv("HOME"); home && *home) return std::string(home) + "/.cache/pbvr";
  return std::nullopt;
}

std::string KernelCacheKey(const std::string& source, const std::string& options, const std::string& device) {
  std::string key = "source " + Hex(Fnv1a(source.data(), source.size())) + " " + std::to_string(source.size()) +
                    " | options " + options + " | device " + device + " | random123 " + Random123Stamp();
  for (char& c : key)
    if (c == '\n' || c == '\r') c = ' ';
  return key;
}

std::optional<KernelBinary> LoadKernelBinary(const std::string& dir, const std::string& key) {
  std::ifstream in(EntryPath(dir, key), std::ios::binary);
  std::string magic, storedKey, sizeAndSum;
  if (!in || !std::getline(in, magic) || magic != kMagic || !std::getline(in, storedKey) || storedKey != key ||
      !std::getline(in, sizeAndSum))
    return std::nullopt;
  KernelBinary binary((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (Header(key, binary) != magic + "\n" + storedKey + "\n" + sizeAndSum + "\n") return std::nullopt;
  return binary;
}

void StoreKernelBinary(const std::string& dir, const std::string& key, const KernelBinary& binary) {
  if (binary.empty()) return;
  std::error_code ec;
  fs::create_directories(dir, ec);
  const fs::path path = EntryPath(dir, key);
  const fs::path tmp = path.string() + ".tmp" + std::to_string(getpid());
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    const std::string header = Header(key, binary);
    out.write(header.data(), std::streamsize(header.size()));
    out.write(reinterpret_cast<const char*>(binary.data()), std::streamsize(binary.size()));
    if (!out.flush()) {
      out.close();
      fs::remove(tmp, ec);
      return;
    }
  }
  fs::rename(tmp, path, ec);
  if (ec) fs::remove(tmp, ec);
}

}  // namespace pbvr
