// The kernel's lane-parallel candidate maths (node/kernels/CandidateLanes.h) against the scalar
// forms it mirrors, run on the OpenCL device: every lane must give the scalar bits, so the vectorised
// kernel renders the scalar kernel's image.
#include <gtest/gtest.h>

#include <cstring>
#include <random>
#include <string>
#include <vector>

#include "node/Camera.h"
#include "node/ClDevice.h"

namespace pbvr {
namespace {

// Per group of 8 lanes: 8 inputs (s t u x0 x1 x2 colour dither) and 13 results (b0..b3, sx sy
// depth weight valid, pixel, hard-core weight, quantized colour, depth key), each 8 lanes long.
constexpr int kOut = 13;

const char* const kCompareLanes = R"CL(
#include "CandidateLanes.h"
#include "CellShape.h"
#include "FragmentPack.h"
__kernel void CompareLanes(__global const float* in, __constant const ViewParams* vp,
                           __global uint* scalarOut, __global uint* laneOut) {
  __global const float* f = in + get_global_id(0) * 64;
  float8 b[4];
  SampleUniformTetrahedron8(vload8(0, f), vload8(1, f), vload8(2, f), b);
  Projection8 p = ProjectPoint8(vp, vload8(3, f), vload8(4, f), vload8(5, f));
  uint8 lane[13] = {as_uint8(b[0]), as_uint8(b[1]), as_uint8(b[2]), as_uint8(b[3]), as_uint8(p.sx),
                    as_uint8(p.sy), as_uint8(p.depth), as_uint8(p.weight), as_uint8(p.valid != 0) & 1u,
                    as_uint8(SplatPixel8(vp, p)), as_uint8(HardCoreWeight8(vp, p.depth)),
                    Quantize10x8(vload8(6, f), vload8(7, f)), DepthKey8(p.depth)};
  __global uint* lo = laneOut + get_global_id(0) * 104;
  __global uint* so = scalarOut + get_global_id(0) * 104;
  for (int r = 0; r < 13; ++r) vstore8(lane[r], r, lo);
  for (int k = 0; k < 8; ++k) {
    float bs[4], x[3] = {f[24 + k], f[32 + k], f[40 + k]};
    SampleUniformTetrahedron(f[k], f[8 + k], f[16 + k], bs);
    Projection q = ProjectPoint(vp, x);
    uint s[13] = {as_uint(bs[0]), as_uint(bs[1]), as_uint(bs[2]), as_uint(bs[3]), as_uint(q.sx), as_uint(q.sy),
                  as_uint(q.depth), as_uint(q.weight), (uint)(q.valid != 0), (uint)SplatPixel(vp, q),
                  as_uint(HardCoreWeight(vp, q.depth)), Quantize10(f[48 + k], f[56 + k]), DepthKey(q.depth)};
    for (int r = 0; r < 13; ++r) so[r * 8 + k] = s[r];
  }
}
)CL";

// Random lanes with the edge cases the selects and clamps must agree on: folds exactly on s + t = 1,
// points behind the camera and off the image, colours outside [0, 1].
std::vector<float> LaneInputs(int groups) {
  std::mt19937 gen(12345);
  std::uniform_real_distribution<float> unit(0.0f, 1.0f), box(-14.0f, 14.0f), colour(-0.1f, 1.1f);
  std::vector<float> in(size_t(groups) * 64);
  for (int g = 0; g < groups; ++g) {
    float* f = &in[size_t(g) * 64];
    for (int k = 0; k < 8; ++k) {
      float s = unit(gen), t = unit(gen), u = unit(gen);
      if (g % 4 == 1) t = 1.0f - s;             // on the first fold
      if (g % 4 == 2) u = 1.0f - t;             // on the second
      f[k] = s; f[8 + k] = t; f[16 + k] = u;
      for (int i = 0; i < 3; ++i) f[(3 + i) * 8 + k] = box(gen);
      f[48 + k] = colour(gen); f[56 + k] = unit(gen);
    }
  }
  return in;
}

void ExpectLanesMatchScalars(const CameraSpec& cam) {
  ClDevice cl = OpenClDevice();
  cl::Program prog(cl.context, std::string(kCompareLanes));
  const std::string options = std::string("-I ") + PBVR_SOURCE_DIR + "/node/kernels -cl-std=CL1.2";
  try {
    prog.build({cl.device}, options.c_str());
  } catch (const cl::BuildError& e) {
    for (auto& l : e.getBuildLog()) ADD_FAILURE() << l.second;
    throw;
  }
  const int groups = 4096;
  std::vector<float> in = LaneInputs(groups);
  device::ViewParams vp = MakeViewParams(cam, 320, 200, {0, 0, 0});
  const size_t outN = size_t(groups) * kOut * 8;
  cl::Buffer inBuf(cl.context, CL_MEM_READ_ONLY | CL_MEM_COPY_HOST_PTR, in.size() * sizeof(float), in.data());
  cl::Buffer vpBuf(cl.context, CL_MEM_READ_ONLY | CL_MEM_COPY_HOST_PTR, sizeof vp, &vp);
  cl::Buffer scalarBuf(cl.context, CL_MEM_WRITE_ONLY, outN * sizeof(uint32_t));
  cl::Buffer laneBuf(cl.context, CL_MEM_WRITE_ONLY, outN * sizeof(uint32_t));
  cl::Kernel k(prog, "CompareLanes");
  k.setArg(0, inBuf); k.setArg(1, vpBuf); k.setArg(2, scalarBuf); k.setArg(3, laneBuf);
  cl.queue.enqueueNDRangeKernel(k, cl::NullRange, cl::NDRange(groups), cl::NullRange);
  std::vector<uint32_t> scalar(outN), lane(outN);
  cl.queue.enqueueReadBuffer(scalarBuf, CL_TRUE, 0, outN * sizeof(uint32_t), scalar.data());
  cl.queue.enqueueReadBuffer(laneBuf, CL_TRUE, 0, outN * sizeof(uint32_t), lane.data());
  int mismatches = 0, onImage = 0, invalid = 0;
  for (size_t i = 0; i < outN; ++i) {
    const int result = int(i / 8 % kOut);
    if (result == 9) onImage += int32_t(scalar[i]) >= 0;
    if (result == 8) invalid += scalar[i] == 0;
    if (scalar[i] != lane[i] && mismatches++ < 10)
      ADD_FAILURE() << "result " << result << " of lane " << i % 8 << " in group " << i / (8 * kOut) << ": scalar "
                    << scalar[i] << ", lane " << lane[i];
  }
  EXPECT_EQ(mismatches, 0);
  // The inputs reach both sides of every branch.
  EXPECT_GT(onImage, groups);
  EXPECT_LT(onImage, groups * 8 - groups);
  if (!cam.parallel) {
    EXPECT_GT(invalid, groups);
  }
}

TEST(CandidateLanes, PerspectiveLanesGiveTheScalarBits) {
  CameraSpec cam;
  cam.position = {0, 0, 10};
  cam.focalPoint = {0, 0, 0};
  cam.viewUp = {0, 1, 0};
  cam.viewAngle = 50;
  ExpectLanesMatchScalars(cam);
}

TEST(CandidateLanes, ParallelLanesGiveTheScalarBits) {
  CameraSpec cam;
  cam.position = {1, 2, 10};
  cam.focalPoint = {1, 2, 0};
  cam.viewUp = {0, 1, 0};
  cam.parallel = true;
  cam.parallelScale = 8.0;
  ExpectLanesMatchScalars(cam);
}

}  // namespace
}  // namespace pbvr
