// The kernel's lane-parallel candidate maths (node/device/kernels/CandidateLanes.h) against the scalar
// forms it mirrors, run on the OpenCL device at both lane counts (PBVR_LANES 8 and 16): every lane
// must give the scalar bits, so the vectorised kernel renders the scalar kernel's image.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <random>
#include <string>
#include <vector>

#include "node/scene/Camera.h"
#include "node/device/ClDevice.h"
#include "node/model/TransferFunction.h"
#include "tests/KernelTestProgram.h"

namespace pbvr {
namespace {

// Per group of L = PBVR_LANES lanes: 8 inputs (s t u x0 x1 x2 colour dither) and 13 results (b0..b3,
// sx sy depth weight valid, pixel, hard-core weight, quantized colour, depth key), each L lanes long.
constexpr int kIn = 8;
constexpr int kOut = 13;
constexpr int kLaneCounts[] = {8, 16};

const char* const kCompareLanes = R"CL(
#include "CandidateLanes.h"
#include "CellShape.h"
#include "FragmentPack.h"
__kernel void CompareLanes(__global const float* in, __constant const ViewParams* vp,
                           __global uint* scalarOut, __global uint* laneOut) {
  const int L = PBVR_LANES;
  __global const float* f = in + get_global_id(0) * 8 * L;
  floatL b[4];
  SampleUniformTetrahedronLanes(vloadL(0, f), vloadL(1, f), vloadL(2, f), b);
  ProjectionLanes p = ProjectPointLanes(vp, vloadL(3, f), vloadL(4, f), vloadL(5, f));
  uintL lane[13] = {as_uintL(b[0]), as_uintL(b[1]), as_uintL(b[2]), as_uintL(b[3]), as_uintL(p.sx),
                    as_uintL(p.sy), as_uintL(p.depth), as_uintL(p.weight), as_uintL(p.valid != 0) & 1u,
                    as_uintL(SplatPixelLanes(vp, p)), as_uintL(HardCoreWeightLanes(vp, p.depth)),
                    Quantize10Lanes(vloadL(6, f), vloadL(7, f)), DepthKeyLanes(p.depth)};
  __global uint* lo = laneOut + get_global_id(0) * 13 * L;
  __global uint* so = scalarOut + get_global_id(0) * 13 * L;
  for (int r = 0; r < 13; ++r) vstoreL(lane[r], r, lo);
  for (int k = 0; k < L; ++k) {
    float bs[4], x[3] = {f[3 * L + k], f[4 * L + k], f[5 * L + k]};
    SampleUniformTetrahedron(f[k], f[L + k], f[2 * L + k], bs);
    Projection q = ProjectPoint(vp, x);
    uint s[13] = {as_uint(bs[0]), as_uint(bs[1]), as_uint(bs[2]), as_uint(bs[3]), as_uint(q.sx), as_uint(q.sy),
                  as_uint(q.depth), as_uint(q.weight), (uint)(q.valid != 0), (uint)SplatPixel(vp, q),
                  as_uint(HardCoreWeight(vp, q.depth)), Quantize10(f[6 * L + k], f[7 * L + k]), DepthKey(q.depth)};
    for (int r = 0; r < 13; ++r) so[r * L + k] = s[r];
  }
}
)CL";

// For the two lookup tests: the scalar lookups at a group's L values s[Lg ..], written beside the
// lanes' results, per lane 4 words (tau, r, g, b).
const char* const kLookupPrelude = R"CL(
#include "CandidateLanes.h"
void StoreBesideScalarLookups(Breakpoints b, __global const float* tau, __global const float* rgb,
                              __global const float* s, int g, const floatL lane[4], __global uint* scalarOut,
                              __global uint* laneOut) {
  const int L = PBVR_LANES;
  for (int k = 0; k < L; ++k) {
    float c[3], sk = s[L * g + k];
    PiecewiseLinearRGBAt(b, rgb, sk, c);
    float scalar[4] = {PiecewiseLinearAt(b, tau, 1, 0, sk), c[0], c[1], c[2]};
    for (int r = 0; r < 4; ++r) {
      scalarOut[(L * g + k) * 4 + r] = as_uint(scalar[r]);
      laneOut[(L * g + k) * 4 + r] = as_uint(((const float*)&lane[r])[k]);
    }
  }
}
)CL";

// Segment lerps against the table lookups, on the lanes InSegmentLanes accepts: tau (1 channel) and
// RGB (3) from one breakpoint table, two segments per group (cell slots, SegmentSlotLanes: even lanes
// one, odd lanes the other); out: per lane 4 words, scalar then lane, and the acceptance.
const char* const kCompareSegments = R"CL(
__kernel void CompareSegments(__global const float* xs, int n, __global const float* tau,
                              __global const float* rgb, __global const float* s,
                              __global uint* scalarOut, __global uint* laneOut, __global int* accepted) {
  int g = get_global_id(0);
  Breakpoints b = PlainBreakpoints(xs, n);
  floatL sL = vloadL(g, s);
  float mid = s[PBVR_LANES * g + (g % PBVR_LANES)], other = s[PBVR_LANES * g + (g + 3) % PBVR_LANES];
  // tau: the pair of a cell spanning the lanes' spread around its value (one segment or two)
  TablePair tpA = PairAt(b, tau, mid, mid - 0.03f, mid + 0.03f), tpB = PairAt(b, tau, other, other - 0.03f, other);
  TableSegment csA = SegmentAt(b, rgb, 3, mid), csB = SegmentAt(b, rgb, 3, other);
  float tSlots[8][PBVR_LANES], cSlots[10][PBVR_LANES];  // a batch of two cells: odd lanes take slot 1
  StorePair(tSlots, 0, &tpA); StorePair(tSlots, 1, &tpB);
  StoreSegment(cSlots, 0, &csA); StoreSegment(cSlots, 1, &csB);
  intL slot = PBVR_LANE_INDEX & 1;
  PairLanes tp = PairSlotLanes(tSlots, 0, slot);
  SegmentLanes cs = SegmentSlotLanes(cSlots, 0, slot);
  intL inTau = InPairLanes(&tp, sL), inCol = InSegmentLanes(&cs, sL);
  floatL wc = SegmentWeightLanes(&cs, sL);
  floatL lane[4] = {PairLerpLanes(&tp, sL), SegmentLerpRGBLanes(&cs, wc, 0), SegmentLerpRGBLanes(&cs, wc, 1),
                    SegmentLerpRGBLanes(&cs, wc, 2)};
  TableSegment tsA = SegmentAt(b, tau, 1, mid), tsB = SegmentAt(b, tau, 1, other);
  float sSlots[10][PBVR_LANES];
  StoreSegment(sSlots, 0, &tsA); StoreSegment(sSlots, 1, &tsB);
  SegmentLanes ts = SegmentSlotLanes(sSlots, 0, slot);
  size_t lanes = get_global_size(0) * PBVR_LANES;
  vstoreL(inTau, g, accepted);
  vstoreL(inCol, g, accepted + lanes);
  vstoreL(InSegmentLanes(&ts, sL), g, accepted + 2 * lanes);  // what tau's segment alone would cover
  StoreBesideScalarLookups(b, tau, rgb, s, g, lane, scalarOut, laneOut);
}
)CL";

// RngBlockLanes against RngBlock: per stream 7 words (u0..u3, dither0..2), scalar then lane.
const char* const kCompareRng = R"CL(
#include "CandidateLanes.h"
__kernel void CompareRng(__global const uint* in, __global uint* scalarOut, __global uint* laneOut) {
  const int L = PBVR_LANES;
  __global const uint* w = in + get_global_id(0) * 6 * L;  // per lane: seed, pass, cell lo, cell hi, m, tag
  uint key[2][PBVR_LANES], ctr[4][PBVR_LANES];
  __global uint* so = scalarOut + get_global_id(0) * 7 * L;
  for (int k = 0; k < L; ++k) {
    __global const uint* a = w + 6 * k;
    RngStream r = RngStart(a[0], a[1], ((ulong)a[3] << 32) | a[2], a[4], a[5]);
    for (int i = 0; i < 2; ++i) key[i][k] = r.key.v[i];
    for (int i = 0; i < 4; ++i) ctr[i][k] = r.ctr.v[i];
    UniformBlock b = RngBlock(&r);
    for (int i = 0; i < 4; ++i) so[i * L + k] = as_uint(b.u[i]);
    for (int i = 0; i < 3; ++i) so[(4 + i) * L + k] = as_uint(b.dither[i]);
  }
  uintL keyL[2] = {vloadL(0, key[0]), vloadL(0, key[1])};
  uintL ctrL[4] = {vloadL(0, ctr[0]), vloadL(0, ctr[1]), vloadL(0, ctr[2]), vloadL(0, ctr[3])};
  UniformBlockLanes r = RngBlockLanes(keyL, ctrL);
  __global uint* lo = laneOut + get_global_id(0) * 7 * L;
  for (int i = 0; i < 4; ++i) vstoreL(as_uintL(r.u[i]), i, lo);
  for (int i = 0; i < 3; ++i) vstoreL(as_uintL(r.dither[i]), 4 + i, lo);
}
)CL";

// PiecewiseLinearAt8 and PiecewiseLinearRGBAt8 against the scalar lookups on every lane, with the
// search grid (grid != 0) or the binary search; out: per lane 4 words (tau, r, g, b).
const char* const kCompareLookups = R"CL(
__kernel void CompareLookups(__global const float* xs, int n, __global const int* grid, int cells, float lo,
                             float invH, __global const float* tau, __global const float* rgb,
                             __global const float* s, __global uint* scalarOut, __global uint* laneOut) {
  int g = get_global_id(0);
  Breakpoints b = {xs, n, cells ? grid : 0, cells, lo, invH};
  floatL sL = vloadL(g, s), cL[3];
  PiecewiseLinearRGBAtLanes(b, rgb, sL, cL);
  floatL lane[4] = {PiecewiseLinearAtLanes(b, tau, 1, 0, sL), cL[0], cL[1], cL[2]};
  StoreBesideScalarLookups(b, tau, rgb, s, g, lane, scalarOut, laneOut);
}
)CL";

cl::Program BuildTestProgram(const ClDevice& cl, const char* source, int lanes, const std::string& extra = "") {
  return test::BuildKernelTestProgram(cl, source, std::string("-I ") + RANDOM123_INC + " -DPBVR_LANES=" +
                                                      std::to_string(lanes) + extra);
}

// Random lanes with the edge cases the selects and clamps must agree on: folds exactly on s + t = 1,
// points behind the camera and off the image, colours outside [0, 1].
std::vector<float> LaneInputs(int groups, int L) {
  std::mt19937 gen(12345);
  std::uniform_real_distribution<float> unit(0.0f, 1.0f), box(-14.0f, 14.0f), colour(-0.1f, 1.1f);
  std::vector<float> in(size_t(groups) * kIn * L);
  for (int g = 0; g < groups; ++g) {
    float* f = &in[size_t(g) * kIn * L];
    for (int k = 0; k < L; ++k) {
      float s = unit(gen), t = unit(gen), u = unit(gen);
      if (g % 4 == 1) t = 1.0f - s;             // on the first fold
      if (g % 4 == 2) u = 1.0f - t;             // on the second
      f[k] = s; f[L + k] = t; f[2 * L + k] = u;
      for (int i = 0; i < 3; ++i) f[(3 + i) * L + k] = box(gen);
      f[6 * L + k] = colour(gen); f[7 * L + k] = unit(gen);
    }
  }
  return in;
}

void ExpectLanesMatchScalars(const CameraSpec& cam, int L) {
  SCOPED_TRACE(std::to_string(L) + " lanes");
  ClDevice cl = OpenClDevice();
  cl::Program prog = BuildTestProgram(cl, kCompareLanes, L);
  const int groups = 4096;
  std::vector<float> in = LaneInputs(groups, L);
  device::ViewParams vp = MakeViewParams(cam, 320, 200, {0, 0, 0});
  const size_t outN = size_t(groups) * kOut * L;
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
    const int result = int(i / L % kOut);
    if (result == 9) onImage += int32_t(scalar[i]) >= 0;
    if (result == 8) invalid += scalar[i] == 0;
    if (scalar[i] != lane[i] && mismatches++ < 10)
      ADD_FAILURE() << "result " << result << " of lane " << i % L << " in group " << i / (L * kOut) << ": scalar "
                    << scalar[i] << ", lane " << lane[i];
  }
  EXPECT_EQ(mismatches, 0);
  // The inputs reach both sides of every branch.
  EXPECT_GT(onImage, groups);
  EXPECT_LT(onImage, groups * L - groups);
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
  for (int lanes : kLaneCounts) ExpectLanesMatchScalars(cam, lanes);
}

TEST(CandidateLanes, ParallelLanesGiveTheScalarBits) {
  CameraSpec cam;
  cam.position = {1, 2, 10};
  cam.focalPoint = {1, 2, 0};
  cam.viewUp = {0, 1, 0};
  cam.parallel = true;
  cam.parallelScale = 8.0;
  for (int lanes : kLaneCounts) ExpectLanesMatchScalars(cam, lanes);
}

// Breakpoints with a repeated one (a step) and values on and off them: wherever InPairLanes
// (tau) or InSegmentLanes (colour) accepts a lane, the lerp over the cell's pair or segment is the
// lookup's bits; the pairs take more lanes than their segments would.
void ExpectSegmentLerpsMatchLookups(int L) {
  SCOPED_TRACE(std::to_string(L) + " lanes");
  ClDevice cl = OpenClDevice();
  cl::Program prog = BuildTestProgram(cl, (std::string(kLookupPrelude) + kCompareSegments).c_str(), L);
  const std::vector<float> xs = {0.0f, 0.1f, 0.35f, 0.35f, 0.6f, 0.61f, 1.0f};
  const std::vector<float> tau = {0.0f, 2.0f, 0.5f, 7.0f, 7.0f, 1.0f, 3.0f};
  std::vector<float> rgb;
  for (size_t i = 0; i < xs.size(); ++i)
    for (int c = 0; c < 3; ++c) rgb.push_back(float((i * 7 + c * 3) % 11) / 10.0f);
  const int groups = 2048;
  std::mt19937 gen(99);
  std::uniform_real_distribution<float> unit(-0.05f, 1.05f), near(-0.02f, 0.02f);
  std::vector<float> s(size_t(groups) * L);
  for (int g = 0; g < groups; ++g) {
    const float centre = unit(gen);
    for (int k = 0; k < L; ++k) s[size_t(g) * L + k] = k == L - 1 ? xs[size_t(g) % xs.size()] : centre + near(gen);
  }
  const size_t n = s.size();
  auto in = [&](const std::vector<float>& v) {
    return cl::Buffer(cl.context, CL_MEM_READ_ONLY | CL_MEM_COPY_HOST_PTR, v.size() * sizeof(float),
                      const_cast<float*>(v.data()));
  };
  cl::Buffer xsBuf = in(xs), tauBuf = in(tau), rgbBuf = in(rgb), sBuf = in(s);
  cl::Buffer scalarBuf(cl.context, CL_MEM_WRITE_ONLY, n * 4 * sizeof(uint32_t));
  cl::Buffer laneBuf(cl.context, CL_MEM_WRITE_ONLY, n * 4 * sizeof(uint32_t));
  cl::Buffer acceptedBuf(cl.context, CL_MEM_WRITE_ONLY, 3 * n * sizeof(int32_t));
  cl::Kernel k(prog, "CompareSegments");
  k.setArg(0, xsBuf); k.setArg(1, int(xs.size())); k.setArg(2, tauBuf); k.setArg(3, rgbBuf); k.setArg(4, sBuf);
  k.setArg(5, scalarBuf); k.setArg(6, laneBuf); k.setArg(7, acceptedBuf);
  cl.queue.enqueueNDRangeKernel(k, cl::NullRange, cl::NDRange(groups), cl::NullRange);
  std::vector<uint32_t> scalar(n * 4), lane(n * 4);
  std::vector<int32_t> accepted(3 * n);
  cl.queue.enqueueReadBuffer(scalarBuf, CL_TRUE, 0, n * 4 * sizeof(uint32_t), scalar.data());
  cl.queue.enqueueReadBuffer(laneBuf, CL_TRUE, 0, n * 4 * sizeof(uint32_t), lane.data());
  cl.queue.enqueueReadBuffer(acceptedBuf, CL_TRUE, 0, 3 * n * sizeof(int32_t), accepted.data());
  size_t used[3] = {}, mismatches = 0;
  for (size_t i = 0; i < n; ++i) {
    for (int a = 0; a < 3; ++a) used[a] += accepted[a * n + i] != 0;
    for (int r = 0; r < 4; ++r)
      if (accepted[(r == 0 ? 0 : n) + i] && scalar[i * 4 + r] != lane[i * 4 + r] && mismatches++ < 10)
        ADD_FAILURE() << "s = " << s[i] << ", result " << r << ": lookup " << scalar[i * 4 + r] << ", lerp "
                      << lane[i * 4 + r];
  }
  EXPECT_EQ(mismatches, 0u);
  for (int a = 0; a < 2; ++a) {
    EXPECT_GT(used[a], n / 2);      // most lanes take the fast path ...
    EXPECT_LT(used[a], n - n / 20);  // ... and the breakpoints, ends and outside values do not
  }
  EXPECT_GT(used[0], used[2] + n / 100) << "the pairs cover lanes across a breakpoint";
}

TEST(CandidateLanes, SegmentLerpsGiveTheLookupBits) {
  for (int lanes : kLaneCounts) ExpectSegmentLerpsMatchLookups(lanes);
}

// L independent streams per group (different keys and counters in every lane, as a batch's
// candidates from different passes): the lanes' uniforms are RngBlock's bits, and they vary.
void ExpectPhiloxLanesMatchRngBlock(int L) {
  SCOPED_TRACE(std::to_string(L) + " lanes");
  ClDevice cl = OpenClDevice();
  cl::Program prog = BuildTestProgram(cl, kCompareRng, L);
  const int groups = 1024;
  std::mt19937 gen(7);
  std::vector<uint32_t> in(size_t(groups) * 6 * L);
  for (auto& w : in) w = gen();
  for (size_t i = 5; i < in.size(); i += 6) in[i] &= 0xFFu;  // the tag's 8 bits
  const size_t words = size_t(7 * L), n = size_t(groups) * words;
  cl::Buffer inBuf(cl.context, CL_MEM_READ_ONLY | CL_MEM_COPY_HOST_PTR, in.size() * sizeof(uint32_t), in.data());
  cl::Buffer scalarBuf(cl.context, CL_MEM_WRITE_ONLY, n * sizeof(uint32_t));
  cl::Buffer laneBuf(cl.context, CL_MEM_WRITE_ONLY, n * sizeof(uint32_t));
  cl::Kernel k(prog, "CompareRng");
  k.setArg(0, inBuf); k.setArg(1, scalarBuf); k.setArg(2, laneBuf);
  cl.queue.enqueueNDRangeKernel(k, cl::NullRange, cl::NDRange(groups), cl::NullRange);
  std::vector<uint32_t> scalar(n), lane(n);
  cl.queue.enqueueReadBuffer(scalarBuf, CL_TRUE, 0, n * sizeof(uint32_t), scalar.data());
  cl.queue.enqueueReadBuffer(laneBuf, CL_TRUE, 0, n * sizeof(uint32_t), lane.data());
  size_t mismatches = 0;
  for (size_t i = 0; i < n; ++i)
    if (scalar[i] != lane[i] && mismatches++ < 10)
      ADD_FAILURE() << "word " << i % words / L << " of lane " << i % L << " in group " << i / words
                    << ": RngBlock " << scalar[i] << ", lanes " << lane[i];
  EXPECT_EQ(mismatches, 0u);
  std::vector<uint32_t> sorted(scalar.begin(), scalar.begin() + words);
  std::sort(sorted.begin(), sorted.end());
  EXPECT_GT(std::unique(sorted.begin(), sorted.end()) - sorted.begin(), long(words) - 6);  // not a constant stream
}

TEST(CandidateLanes, PhiloxLanesGiveRngBlockBits) {
  for (int lanes : kLaneCounts) ExpectPhiloxLanesMatchRngBlock(lanes);
}

const char* const kComparePermutes = R"CL(
#include "CandidateLanes.h"
__kernel void ComparePermutes(__global const float* x, __global const int* idx, __global float* f, __global int* i) {
  size_t g = get_global_id(0);
  floatL v = vloadL(g, x);
  intL k = vloadL(g, idx);
  vstoreL(PermuteLanes(v, k), g, f);
  vstoreL(PermuteIntLanes(as_intL(v), k), g, i);
}
)CL";

// PermuteLanes and PermuteIntLanes (the gathers of a batch's cell slots) give lane k the bits of
// lane idx[k], through clang's x86 permutes (PoCL) and through OpenCL's shuffle.
void ExpectPermutesPickTheNamedLanes(int L, const std::string& extra) {
  SCOPED_TRACE(std::to_string(L) + " lanes" + extra);
  ClDevice cl = OpenClDevice();
  cl::Program prog = BuildTestProgram(cl, kComparePermutes, L, extra);
  const int groups = 512;
  std::mt19937 gen{uint32_t(L)};
  std::vector<float> x(size_t(groups) * L);
  std::vector<int> idx(x.size());
  for (size_t k = 0; k < x.size(); ++k) {
    x[k] = std::uniform_real_distribution<float>(-1e3f, 1e3f)(gen);
    idx[k] = k / L % 4 == 0 ? 0 : int(gen() % uint32_t(L));  // every fourth group: a broadcast
  }
  x[5] = NAN;
  const size_t bytes = x.size() * 4;
  cl::Buffer xb(cl.context, CL_MEM_READ_ONLY | CL_MEM_COPY_HOST_PTR, bytes, x.data());
  cl::Buffer ib(cl.context, CL_MEM_READ_ONLY | CL_MEM_COPY_HOST_PTR, bytes, idx.data());
  cl::Buffer fo(cl.context, CL_MEM_WRITE_ONLY, bytes), io(cl.context, CL_MEM_WRITE_ONLY, bytes);
  cl::Kernel k(prog, "ComparePermutes");
  k.setArg(0, xb); k.setArg(1, ib); k.setArg(2, fo); k.setArg(3, io);
  cl.queue.enqueueNDRangeKernel(k, cl::NullRange, cl::NDRange(groups), cl::NullRange);
  std::vector<uint32_t> f(x.size()), i(x.size());
  cl.queue.enqueueReadBuffer(fo, CL_TRUE, 0, bytes, f.data());
  cl.queue.enqueueReadBuffer(io, CL_TRUE, 0, bytes, i.data());
  size_t mismatches = 0;
  for (size_t k = 0; k < x.size(); ++k) {
    uint32_t want;
    std::memcpy(&want, &x[k / L * L + size_t(idx[k])], 4);
    if ((f[k] != want || i[k] != want) && mismatches++ < 10)
      ADD_FAILURE() << "lane " << k % L << " of group " << k / L << " from lane " << idx[k] << ": want " << want
                    << ", float " << f[k] << ", int " << i[k];
  }
  EXPECT_EQ(mismatches, 0u);
}

TEST(CandidateLanes, PermutesPickTheNamedLanes) {
  const bool pocl = OpenClDevice().description.find("Portable Computing Language") != std::string::npos;
  for (int lanes : kLaneCounts) {
    ExpectPermutesPickTheNamedLanes(lanes, "");
    if (pocl) ExpectPermutesPickTheNamedLanes(lanes, " -DPBVR_CLANG_BUILTINS");
  }
}

// Tables of 1, 2 and 300 breakpoints (the last with repeated ones, as refined tau~ tables have) and
// values on breakpoints, between them, outside the table, infinite and NaN: every lane's lookup is
// the scalar lookup's bits, with the search grid and with the binary search.
void ExpectLookupLanesMatchScalars(const std::vector<float>& xs, bool useGrid, int L) {
  SCOPED_TRACE(std::to_string(L) + " lanes, " + std::to_string(xs.size()) + " breakpoints");
  ClDevice cl = OpenClDevice();
  cl::Program prog = BuildTestProgram(cl, (std::string(kLookupPrelude) + kCompareLookups).c_str(), L);
  std::mt19937 gen(uint32_t(xs.size()) * 2 + useGrid);
  std::uniform_real_distribution<float> unit(0.0f, 1.0f), wide(-0.2f, 1.2f);
  std::vector<float> tau, rgb;
  for (size_t i = 0; i < xs.size(); ++i) {
    tau.push_back(i % 7 == 3 ? 0.0f : 10.0f * unit(gen));
    for (int c = 0; c < 3; ++c) rgb.push_back(unit(gen));
  }
  const int groups = 2048;
  std::vector<float> s(size_t(groups) * L);
  for (size_t i = 0; i < s.size(); ++i) {
    const int kind = int(gen() % 8);
    s[i] = kind == 0 ? xs[gen() % xs.size()] : kind == 1 ? std::nextafter(xs[gen() % xs.size()], 2.0f) : wide(gen);
  }
  s[3] = NAN; s[12] = INFINITY; s[21] = -INFINITY;
  SegmentGrid grid = MakeSegmentGrid(xs);
  const size_t n = s.size();
  auto in = [&](const void* p, size_t bytes) {
    return cl::Buffer(cl.context, CL_MEM_READ_ONLY | CL_MEM_COPY_HOST_PTR, bytes, const_cast<void*>(p));
  };
  grid.cells.push_back(0);  // a buffer may not be empty
  cl::Buffer xsBuf = in(xs.data(), xs.size() * 4), gridBuf = in(grid.cells.data(), grid.cells.size() * 4),
             tauBuf = in(tau.data(), tau.size() * 4), rgbBuf = in(rgb.data(), rgb.size() * 4),
             sBuf = in(s.data(), n * 4);
  cl::Buffer scalarBuf(cl.context, CL_MEM_WRITE_ONLY, n * 4 * sizeof(uint32_t));
  cl::Buffer laneBuf(cl.context, CL_MEM_WRITE_ONLY, n * 4 * sizeof(uint32_t));
  cl::Kernel k(prog, "CompareLookups");
  int a = 0;
  k.setArg(a++, xsBuf); k.setArg(a++, int(xs.size())); k.setArg(a++, gridBuf);
  k.setArg(a++, useGrid ? int(grid.cells.size()) - 1 : 0); k.setArg(a++, grid.lo); k.setArg(a++, grid.invH);
  k.setArg(a++, tauBuf); k.setArg(a++, rgbBuf); k.setArg(a++, sBuf); k.setArg(a++, scalarBuf); k.setArg(a++, laneBuf);
  cl.queue.enqueueNDRangeKernel(k, cl::NullRange, cl::NDRange(groups), cl::NullRange);
  std::vector<uint32_t> scalar(n * 4), lane(n * 4);
  cl.queue.enqueueReadBuffer(scalarBuf, CL_TRUE, 0, n * 4 * sizeof(uint32_t), scalar.data());
  cl.queue.enqueueReadBuffer(laneBuf, CL_TRUE, 0, n * 4 * sizeof(uint32_t), lane.data());
  size_t mismatches = 0, distinct = 0;
  for (size_t i = 0; i < n * 4; ++i) {
    distinct += i >= 4 && scalar[i] != scalar[i - 4];
    if (scalar[i] != lane[i] && mismatches++ < 10)
      ADD_FAILURE() << xs.size() << " breakpoints, s = " << s[i / 4] << ", result " << i % 4 << ": lookup "
                    << scalar[i] << ", lanes " << lane[i];
  }
  EXPECT_EQ(mismatches, 0u);
  if (xs.size() > 1) {
    EXPECT_GT(distinct, n);  // the values vary from lane to lane
  }
}

std::vector<float> RefinedBreakpoints() {
  std::mt19937 gen(5);
  std::uniform_real_distribution<float> unit(0.0f, 1.0f);
  std::vector<float> xs(300);
  for (auto& x : xs) x = unit(gen);
  std::sort(xs.begin(), xs.end());
  for (size_t i = 10; i < xs.size(); i += 37) xs[i] = xs[i - 1];  // steps
  return xs;
}

TEST(CandidateLanes, LookupLanesGiveTheLookupBitsWithTheGrid) {
  for (int lanes : kLaneCounts) {
    ExpectLookupLanesMatchScalars(RefinedBreakpoints(), true, lanes);
    ExpectLookupLanesMatchScalars({0.25f, 0.75f}, true, lanes);
  }
}

TEST(CandidateLanes, LookupLanesGiveTheLookupBitsByBinarySearch) {
  for (int lanes : kLaneCounts) {
    ExpectLookupLanesMatchScalars(RefinedBreakpoints(), false, lanes);
    ExpectLookupLanesMatchScalars({0.25f, 0.75f}, false, lanes);
    ExpectLookupLanesMatchScalars({0.5f}, false, lanes);
  }
}

// PTRS for L passes at once (node/device/kernels/PoissonLanes.h): per group one mean and cell, lane k pass
// firstPass + k; out per lane: the first attempt in lanes (-1: rejected) and the scalar count.
const char* const kComparePtrs = R"CL(
#include "PoissonLanes.h"
__kernel void ComparePtrs(__global const double* lambda, __global const uint* cell, __global int* laneOut,
                          __global uint* scalarOut) {
  const int L = PBVR_LANES;
  size_t g = get_global_id(0);
  PtrsParams q = PtrsStart(lambda[g]);
  ulong id = ((ulong)cell[3 * g + 1] << 32) | cell[3 * g];
  vstoreL(PtrsFirstAttemptLanes(&q, 7u, cell[3 * g + 2], id), g, laneOut);
  for (int k = 0; k < L; ++k) {
    RngStream r = RngStart(7u, cell[3 * g + 2] + (uint)k, id, 0u, PBVR_TAG_COUNT);
    scalarOut[g * L + k] = SamplePoissonPtrsWith(&q, &r);
  }
}
)CL";

// Every count the lanes accept is the scalar sampler's; they reject a few (the scalar redraw then
// runs) but accept most, at small and large means.
void ExpectPtrsLanesMatchScalar(int L) {
  SCOPED_TRACE(std::to_string(L) + " lanes");
  ClDevice cl = OpenClDevice();
  cl::Program prog = BuildTestProgram(cl, kComparePtrs, L);
  const int groups = 6000;
  std::mt19937 gen(11);
  const double means[] = {10.0, 10.5, 13.0, 31.0, 250.0, 1e4, 3e6};
  std::vector<double> lambda(groups);
  std::vector<uint32_t> cell(size_t(groups) * 3);
  for (int g = 0; g < groups; ++g) {
    lambda[size_t(g)] = means[g % 7] * (1.0 + 1e-3 * (g / 7));
    for (int i = 0; i < 3; ++i) cell[size_t(g) * 3 + size_t(i)] = gen();
  }
  cl::Buffer lamBuf(cl.context, CL_MEM_READ_ONLY | CL_MEM_COPY_HOST_PTR, lambda.size() * sizeof(double), lambda.data());
  cl::Buffer cellBuf(cl.context, CL_MEM_READ_ONLY | CL_MEM_COPY_HOST_PTR, cell.size() * sizeof(uint32_t), cell.data());
  const size_t n = size_t(groups) * L;
  cl::Buffer laneBuf(cl.context, CL_MEM_WRITE_ONLY, n * sizeof(int32_t));
  cl::Buffer scalarBuf(cl.context, CL_MEM_WRITE_ONLY, n * sizeof(uint32_t));
  cl::Kernel k(prog, "ComparePtrs");
  k.setArg(0, lamBuf); k.setArg(1, cellBuf); k.setArg(2, laneBuf); k.setArg(3, scalarBuf);
  cl.queue.enqueueNDRangeKernel(k, cl::NullRange, cl::NDRange(groups), cl::NullRange);
  std::vector<int32_t> lane(n);
  std::vector<uint32_t> scalar(n);
  cl.queue.enqueueReadBuffer(laneBuf, CL_TRUE, 0, n * sizeof(int32_t), lane.data());
  cl.queue.enqueueReadBuffer(scalarBuf, CL_TRUE, 0, n * sizeof(uint32_t), scalar.data());
  size_t rejected[7] = {}, mismatches = 0;
  for (size_t i = 0; i < n; ++i) {
    if (lane[i] < 0) { ++rejected[i / L % 7]; continue; }
    if (uint32_t(lane[i]) != scalar[i] && mismatches++ < 10)
      ADD_FAILURE() << "lane " << i % L << " of group " << i / L << " (mean " << lambda[i / L] << "): lanes "
                    << lane[i] << ", scalar " << scalar[i];
  }
  EXPECT_EQ(mismatches, 0u);
  for (int m = 0; m < 7; ++m) {
    SCOPED_TRACE("mean " + std::to_string(means[m]));
    const double share = double(rejected[m]) / double(n / 7);
    EXPECT_GT(share, 0.0) << "the scalar redraw is exercised";
    EXPECT_LT(share, 0.3);  // PTRS accepts 75-89 % at its first attempt for means of 10 and more
  }
}

TEST(CandidateLanes, PtrsLanesGiveTheScalarCounts) {
  for (int lanes : kLaneCounts) ExpectPtrsLanesMatchScalar(lanes);
}

}  // namespace
}  // namespace pbvr
