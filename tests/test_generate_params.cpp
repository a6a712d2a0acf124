// GenerateProject's scalar parameters (node/device/kernels/GenerateParams.h) as the device sees them:
// the offset and size of every field and the struct's size, read by a kernel built from the same
// header, against the layout the host checks at compile time (node/device/GenerateParamsLayout.h); and
// the struct passed by value arriving byte for byte. Then GenerateProject's arguments against the
// host's list of them, and WarmUp's launch.
#include <gtest/gtest.h>

#include <cstring>
#include <fstream>
#include <iterator>
#include <sstream>
#include <string>
#include <vector>

#include "node/device/ClDevice.h"
#include "node/device/GenerateParamsLayout.h"
#include "node/device/ParticleRenderer.h"
#include "tests/KernelTestProgram.h"

namespace pbvr {
namespace {

using device::GenerateParams;
using device::kGenerateParamsFields;

// Per field (in PBVR_GENERATE_PARAMS_FIELDS' order) its offset and size as the device lays it out,
// after the struct's size; and the struct, received by value, copied back.
std::string LayoutKernelSource() {
  std::string body;
#define PBVR_WRITE_FIELD(f, T, offset) \
  body += "  layout[k++] = OffsetIn(&p, &p." #f "); layout[k++] = (uint)sizeof(p." #f ");\n";
  PBVR_GENERATE_PARAMS_FIELDS(PBVR_WRITE_FIELD)
#undef PBVR_WRITE_FIELD
  return R"CL(
#include "GenerateParams.h"
uint OffsetIn(const GenerateParams* p, const void* field) { return (uint)((const char*)field - (const char*)p); }
__kernel void ReadLayout(GenerateParams p, __global uint* layout, __global GenerateParams* echo) {
  uint k = 0;
  layout[k++] = (uint)sizeof(GenerateParams);
)CL" + body + R"CL(
  *echo = p;
}
)CL";
}

cl::Program BuildLayoutProgram(const ClDevice& cl) { return test::BuildKernelTestProgram(cl, LayoutKernelSource(), ""); }

TEST(GenerateParams, DeviceSeesTheHostLayout) {
  ClDevice cl = OpenClDevice();
  cl::Program prog = BuildLayoutProgram(cl);
  cl::Kernel kernel(prog, "ReadLayout");
  constexpr size_t kFields = std::size(kGenerateParamsFields);
  // Every byte distinct, so a field read from the wrong bytes or a byte lost on the way shows.
  GenerateParams sent;
  unsigned char* bytes = reinterpret_cast<unsigned char*>(&sent);
  for (size_t i = 0; i < sizeof sent; ++i) bytes[i] = static_cast<unsigned char>(i * 7 + 1);
  cl::Buffer layout(cl.context, CL_MEM_WRITE_ONLY, (1 + 2 * kFields) * sizeof(cl_uint));
  cl::Buffer echo(cl.context, CL_MEM_WRITE_ONLY, sizeof(GenerateParams));
  kernel.setArg(0, sent);
  kernel.setArg(1, layout);
  kernel.setArg(2, echo);
  cl.queue.enqueueNDRangeKernel(kernel, cl::NullRange, cl::NDRange(1), cl::NDRange(1));
  std::vector<cl_uint> seen(1 + 2 * kFields);
  GenerateParams received;
  cl.queue.enqueueReadBuffer(layout, CL_TRUE, 0, seen.size() * sizeof(cl_uint), seen.data());
  cl.queue.enqueueReadBuffer(echo, CL_TRUE, 0, sizeof received, &received);

  EXPECT_EQ(seen[0], sizeof(GenerateParams));
  const char* names[] = {
#define PBVR_FIELD_NAME(f, T, offset) #f,
      PBVR_GENERATE_PARAMS_FIELDS(PBVR_FIELD_NAME)
#undef PBVR_FIELD_NAME
  };
  for (size_t k = 0; k < kFields; ++k) {
    EXPECT_EQ(seen[1 + 2 * k], kGenerateParamsFields[k].offset) << names[k] << ": offset";
    EXPECT_EQ(seen[2 + 2 * k], kGenerateParamsFields[k].bytes) << names[k] << ": size";
  }
  EXPECT_EQ(std::memcmp(&received, &sent, sizeof sent), 0) << "the struct passed by value came back changed";
}

// The kernel's arguments as the host sets them: the buffers by kGenerateBufferArgs' names and in its
// order (__constant for the view, __global for the rest), then the parameters. Argument names need a
// build with -cl-kernel-arg-info, so the kernel is built here from its file.
TEST(GenerateParams, HostListsTheKernelsArgumentsInItsOrder) {
  ClDevice cl = OpenClDevice();
  std::ifstream file(std::string(PBVR_SOURCE_DIR) + "/node/device/kernels/GenerateProject.cl");
  ASSERT_TRUE(file) << "GenerateProject.cl";
  std::stringstream source;
  source << file.rdbuf();
  cl::Program prog(cl.context, source.str());
  const std::string options = std::string("-I ") + PBVR_SOURCE_DIR + "/node/device/kernels -I " + RANDOM123_INC +
                              " -cl-std=CL1.2 -cl-kernel-arg-info";
  try {
    prog.build({cl.device}, options.c_str());
  } catch (const cl::BuildError& e) {
    for (auto& l : e.getBuildLog()) ADD_FAILURE() << l.second;
    throw;
  }
  cl::Kernel kernel(prog, "GenerateProject");
  const cl_uint buffers = ParticleRenderer::kGenerateBuffers;
  ASSERT_EQ(kernel.getInfo<CL_KERNEL_NUM_ARGS>(), buffers + 1);
  for (cl_uint a = 0; a < buffers; ++a) {
    const std::string name = ParticleRenderer::kGenerateBufferArgs[a].name;
    EXPECT_EQ(kernel.getArgInfo<CL_KERNEL_ARG_NAME>(a), name) << "argument " << a;
    EXPECT_EQ(kernel.getArgInfo<CL_KERNEL_ARG_ADDRESS_QUALIFIER>(a),
              cl_kernel_arg_address_qualifier(name == "vp" ? CL_KERNEL_ARG_ADDRESS_CONSTANT : CL_KERNEL_ARG_ADDRESS_GLOBAL))
        << name;
  }
  EXPECT_EQ(kernel.getArgInfo<CL_KERNEL_ARG_TYPE_NAME>(buffers), "GenerateParams");
  EXPECT_EQ(kernel.getArgInfo<CL_KERNEL_ARG_ADDRESS_QUALIFIER>(buffers),
            cl_kernel_arg_address_qualifier(CL_KERNEL_ARG_ADDRESS_PRIVATE));
}

// WarmUp sets every argument of the real kernel (the embedded build) by its type and launches it.
TEST(GenerateParams, WarmUpLaunchesTheKernel) {
  ClDevice cl = OpenClDevice();
  EXPECT_TRUE(ParticleRenderer::WarmUp(cl));
}

}  // namespace
}  // namespace pbvr
