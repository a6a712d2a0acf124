// libFuzzer target: the scene parser on arbitrary bytes. Any input either parses or throws one of
// pbvr's errors (UsageError for a scene); anything else (another exception, a crash, a sanitizer
// report) is a bug.
#include <cstddef>
#include <cstdint>
#include <string>

#include "pbvr/Error.hpp"
#include "pbvr/Settings.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    pbvr::FrameSettings s = pbvr::ParseFrameSettings(text, "/nonexistent-fuzz-dir");
    (void)s;
  } catch (const pbvr::InternalError&) {
    __builtin_trap();  // "internal" is for real bugs only
  } catch (const pbvr::Error&) {
  }
  return 0;
}
