// Device start-up messages (node/device/ClDevice.h): a failed kernel build is reported in one line.
#include <gtest/gtest.h>

#include "node/device/ClDevice.h"

namespace pbvr {
namespace {

TEST(ClDevice, BuildFailureNamesTheFirstErrorLine) {
  const std::string pocl =
      "warning: /tmp/k.cl:3:1: unused variable 'x'\n"
      "error: /tmp/k.cl:9:5: program scope variable must reside in constant address space\n"
      "error: /tmp/k.cl:12:1: expected ';'\n2 errors generated.\n";
  EXPECT_EQ(FirstBuildError(pocl), "error: /tmp/k.cl:9:5: program scope variable must reside in constant address space");
  EXPECT_EQ(FirstBuildError("<kernel>:4:2: error: use of undeclared identifier 'q'\n"),
            "<kernel>:4:2: error: use of undeclared identifier 'q'");  // the line, not from the word on
  EXPECT_EQ(FirstBuildError("ptxas fatal: out of registers\nmore\n"), "ptxas fatal: out of registers");
  EXPECT_EQ(FirstBuildError(""), "(empty build log)");
}

}  // namespace
}  // namespace pbvr
