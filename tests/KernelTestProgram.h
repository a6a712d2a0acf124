// Builds an ad-hoc OpenCL test program against the kernel headers (node/device/kernels on the
// include path); a build error fails the test with the compiler's log, then rethrows.
#pragma once
#include <gtest/gtest.h>

#include <string>

#include "node/device/ClDevice.h"

namespace pbvr::test {

inline cl::Program BuildKernelTestProgram(const ClDevice& cl, const std::string& source, const std::string& extraOptions) {
  cl::Program prog(cl.context, source);
  const std::string options = std::string("-I ") + PBVR_SOURCE_DIR + "/node/device/kernels -cl-std=CL1.2 " + extraOptions;
  try {
    prog.build({cl.device}, options.c_str());
  } catch (const cl::BuildError& e) {
    for (auto& l : e.getBuildLog()) ADD_FAILURE() << l.second;
    throw;
  }
  return prog;
}

}  // namespace pbvr::test
