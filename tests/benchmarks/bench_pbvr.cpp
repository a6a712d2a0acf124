// Google Benchmark micro-benchmarks of the three hot steps: per-cell setup (count majorant and
// transfer-function culling), generate+project (the OpenCL kernel), and pass averaging.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>
#include <ctime>
#include <string>

#include "common/Image.h"
#include "compositor/MinZMerge.h"
#include "compositor/PassAverager.h"
#include "node/scene/Camera.h"
#include "node/model/CellSetup.h"
#include "node/model/CellRanges.h"
#include "node/device/ClDevice.h"
#include "common/ParallelFor.h"
#include "node/scene/DemoScene.h"
#include "node/device/ParticleRenderer.h"
#include "node/device/WorkPlan.h"
#include "node/opacity/ProjectedOpacity.h"
#include "tests/benchmarks/CellKindBox.h"
#include "tests/benchmarks/KernelLimits.h"

namespace pbvr {
extern const char* const kKernelSource;  // the embedded program (cmake/EmbedKernel.cmake)
namespace {

// A box of n^3 cubes split into 6 tets each, field = distance from the centre.
MeshPartition MakeTetBox(int n) {
  MeshPartition m;
  auto id = [n](int i, int j, int k) { return (k * (n + 1) + j) * (n + 1) + i; };
  for (int k = 0; k <= n; ++k)
    for (int j = 0; j <= n; ++j)
      for (int i = 0; i <= n; ++i) {
        float x = float(i) / n - 0.5f, y = float(j) / n - 0.5f, z = float(k) / n - 0.5f;
        m.points.insert(m.points.end(), {x, y, z});
        m.scalars.push_back(std::sqrt(x * x + y * y + z * z));
      }
  for (int k = 0; k < n; ++k)
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i) {
        int a = id(i, j, k), b = id(i + 1, j, k), c = id(i + 1, j + 1, k), d = id(i, j + 1, k);
        int e = id(i, j, k + 1), f = id(i + 1, j, k + 1), g = id(i + 1, j + 1, k + 1), h = id(i, j + 1, k + 1);
        for (auto t : {std::array{a, b, c, g}, std::array{a, c, d, g}, std::array{a, d, h, g},
                       std::array{a, h, e, g}, std::array{a, e, f, g}, std::array{a, f, b, g}}) {
          m.connectivity.insert(m.connectivity.end(), t.begin(), t.end());
          m.offsets.push_back(int64_t(m.connectivity.size()));
          m.kinds.push_back(kTetra);
          m.globalCellIds.push_back(m.globalCellIds.size());
        }
      }
  m.bounds = {-0.5, 0.5, -0.5, 0.5, -0.5, 0.5};
  m.scalarRange = {0, std::sqrt(0.75)};
  return m;
}

TransferFunctionSpec ShellTransferFunction(double alpha) {
  TransferFunctionSpec tf;
  tf.rgbPoints = {0, 0.2, 0.3, 0.9, 1, 0.9, 0.3, 0.1};
  tf.points = {0, 0, 0.5, 0, 0.45, 0, 0.5, 0, 0.55, alpha, 0.5, 0, 0.7, 0, 0.5, 0, 1, 0, 0.5, 0};
  tf.unitDistance = 0.05;
  return tf;
}

void BM_CellSetupAndCulling(benchmark::State& state) {
  MeshPartition mesh = MakeTetBox(int(state.range(0)));
  TransferFunction tf(ShellTransferFunction(0.5), mesh.scalarRange[0], mesh.scalarRange[1]);
  int64_t culled = 0;
  for (auto _ : state) {
    CellSetup cells = PrepareCells(mesh, tf, false);
    culled = cells.culledByTransferFunction;
    benchmark::DoNotOptimize(cells.majorant.data());
  }
  state.SetItemsProcessed(state.iterations() * mesh.CellCount());
  state.counters["culled_fraction"] = double(culled) / double(mesh.CellCount());
}
BENCHMARK(BM_CellSetupAndCulling)->Arg(40)->Unit(benchmark::kMillisecond)->UseRealTime();

// Cells the transfer function makes invisible: with the per-cell ranges computed once per mesh and
// field, each costs one range check against the transfer function's support.
void BM_TransferFunctionCulling(benchmark::State& state) {
  MeshPartition mesh = MakeTetBox(int(state.range(0)));
  TransferFunctionSpec spec = ShellTransferFunction(0.5);
  spec.points = {0, 0, 0.5, 0, 0.98, 0, 0.5, 0, 0.99, 0.5, 0.5, 0, 1, 0, 0.5, 0};  // only s near the box corners
  TransferFunction tf(spec, mesh.scalarRange[0], 2.0 * mesh.scalarRange[1]);         // ... beyond the data: all culled
  const CellRanges ranges = ComputeCellRanges(mesh);
  int64_t culled = 0;
  for (auto _ : state) {
    CellSetup cells = PrepareCells(mesh, ranges, tf, false);
    culled = cells.culledByTransferFunction;
    benchmark::DoNotOptimize(cells.visible.data());
  }
  state.SetItemsProcessed(state.iterations() * culled);
  state.counters["threads"] = HostThreads();
  state.counters["culled_fraction"] = double(culled) / double(mesh.CellCount());
}
BENCHMARK(BM_TransferFunctionCulling)->Arg(60)->Unit(benchmark::kMillisecond)->UseRealTime();

// The once-per-mesh-and-field part: each cell's scalar range.
void BM_CellRanges(benchmark::State& state) {
  MeshPartition mesh = MakeTetBox(int(state.range(0)));
  for (auto _ : state) {
    CellRanges ranges = ComputeCellRanges(mesh);
    benchmark::DoNotOptimize(ranges.lo.data());
  }
  state.SetItemsProcessed(state.iterations() * mesh.CellCount());
}
BENCHMARK(BM_CellRanges)->Arg(60)->Unit(benchmark::kMillisecond)->UseRealTime();

// The shell's opacity and colour in 64 breakpoints each across it (a transfer function edited
// point by point): many cells straddle a breakpoint.
TransferFunctionSpec FineShellTransferFunction() {
  TransferFunctionSpec tf = ShellTransferFunction(0.3);
  tf.points.clear();
  tf.rgbPoints.clear();
  for (int i = 0; i < 64; ++i) {
    const double x = 0.4 + 0.35 * i / 63.0, wave = 0.5 + 0.5 * std::sin(i * 0.7);
    tf.points.insert(tf.points.end(), {x, i == 0 || i == 63 ? 0.0 : 0.3 * wave, 0.5, 0});
    tf.rgbPoints.insert(tf.rgbPoints.end(), {x, wave, 0.3, 1 - wave});
  }
  return tf;
}

// The frame the plan and generate+project benchmarks render: the 40^3-cube box with a shell
// transfer function, seen from a corner at 512 x 512.
struct ShellFrame {
  explicit ShellFrame(const TransferFunctionSpec& spec = ShellTransferFunction(0.3), MeshPartition m = MakeTetBox(40))
      : mesh(std::move(m)), tf(spec, mesh.scalarRange[0], mesh.scalarRange[1]) {}
  MeshPartition mesh;
  TransferFunction tf;
  CellSetup cells = PrepareCells(mesh, tf, false);
  device::ViewParams view = CornerView(mesh);

  static device::ViewParams CornerView(const MeshPartition& m, int side = 512) {
    CameraSpec cam;
    cam.position = {1.2, -1.6, 1.0};
    cam.viewUp = {0, 0, 1};
    return MakeViewParams(cam, side, side, m.origin);
  }
};

// A frame's plan: each visible cell's view bound and its work items (per frame, before the kernel).
void BM_PlanWork(benchmark::State& state) {
  const ShellFrame f;
  for (auto _ : state) {
    WorkPlan plan = PlanWork(f.mesh, f.cells, f.view, CountMode::kPoisson, 0, nullptr, &f.tf);
    benchmark::DoNotOptimize(plan.cell.data());
  }
  state.SetItemsProcessed(state.iterations() * int64_t(f.cells.visible.size()));
}
BENCHMARK(BM_PlanWork)->Unit(benchmark::kMillisecond)->UseRealTime();

// The process's CPU seconds (every thread's): rates per CPU second hold on a loaded machine, where the
// wall-clock rates drop with the share of the cores the benchmark gets.
double ProcessCpuSeconds() {
  timespec t;
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return double(t.tv_sec) + 1e-9 * double(t.tv_nsec);
}

// `define`: a macro the program is built with besides the device's options (the kernel's
// benchmark-only variants, GenerateProject.cl).
void GenerateProject(benchmark::State& state, const ShellFrame& f, int passArg = 0, const char* define = nullptr) {
  const device::ViewParams& view = f.view;
  ClDevice cl = OpenClDevice();
  if (define) {
    cl.program = cl::Program(cl.context, std::string(kKernelSource));
    cl.program.build({cl.device}, (cl.buildOptions + " -D" + define).c_str());
  }
  ParticleRenderer renderer(cl, f.mesh, f.tf, f.cells);
  RenderSpec spec;
  GenerateStats stats;
  const uint32_t passes = uint32_t(state.range(passArg));
  renderer.RenderPasses(view, spec, 0, passes, stats);  // warm-up: kernel compile, plan
  stats = {};
  uint32_t first = 0;
  const double cpu0 = ProcessCpuSeconds();
  for (auto _ : state)
    benchmark::DoNotOptimize(renderer.RenderPasses(view, spec, first += passes, passes, stats).fragments);
  const double cpu = ProcessCpuSeconds() - cpu0;
  state.SetItemsProcessed(int64_t(stats.particles));
  state.counters["candidates/s"] = benchmark::Counter(double(stats.candidates), benchmark::Counter::kIsRate);
  state.counters["particles/cpu_s"] = cpu > 0 ? double(stats.particles) / cpu : 0.0;
}
void BM_GenerateProject(benchmark::State& state) { GenerateProject(state, ShellFrame()); }
BENCHMARK(BM_GenerateProject)->Arg(2)->Arg(16)->Arg(64)->Unit(benchmark::kMillisecond)->UseRealTime();

// The kernel against its z-buffer traffic (docs/performance.md, "The kernel's limit"): the same frame
// with every depth test in the first 256 KB of the z-buffers, always cached (arg 1:
// PBVR_BENCH_CACHED_DEPTH_TESTS), or with none at all (2: PBVR_BENCH_NO_DEPTH_TESTS); 0: the kernel.
// Args: variant, passes.
void BM_GenerateProjectDepthTests(benchmark::State& state) {
  const char* const kDefines[] = {nullptr, "PBVR_BENCH_CACHED_DEPTH_TESTS", "PBVR_BENCH_NO_DEPTH_TESTS"};
  GenerateProject(state, ShellFrame(), 1, kDefines[state.range(0)]);
}
BENCHMARK(BM_GenerateProjectDepthTests)
    ->ArgsProduct({{0, 1, 2}, {64}})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

// The same frame with FineShellTransferFunction: the lookups of cells that straddle a breakpoint.
void BM_GenerateProjectFineTable(benchmark::State& state) {
  GenerateProject(state, ShellFrame(FineShellTransferFunction()));
}
BENCHMARK(BM_GenerateProjectFineTable)->Arg(16)->Unit(benchmark::kMillisecond)->UseRealTime();

// The same frame on the box's cubes as cells of one VTK type (CellKindBox.h; n = 40 cubes a side,
// 20 for the quadratic types, whose cells become 8 linear children each): particles per second by
// cell type at equal geometry and field. Args: VTK type, passes.
void BM_GenerateProjectCellKind(benchmark::State& state) {
  const int type = int(state.range(0));
  const bool quadratic = type == VTK_QUADRATIC_TETRA || type == VTK_QUADRATIC_HEXAHEDRON ||
                         type == VTK_TRIQUADRATIC_HEXAHEDRON;
  const ShellFrame f(ShellTransferFunction(0.3), bench::MakeCellKindBox(quadratic ? 20 : 40, type));
  state.counters["cells"] = double(f.mesh.CellCount());
  GenerateProject(state, f, 1);
}
BENCHMARK(BM_GenerateProjectCellKind)
    ->ArgsProduct({{VTK_TETRA, VTK_HEXAHEDRON, VTK_WEDGE, VTK_PYRAMID, VTK_QUADRATIC_TETRA, VTK_QUADRATIC_HEXAHEDRON,
                    VTK_TRIQUADRATIC_HEXAHEDRON},
                   {16, 64}})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

// The opacity from rays (node/opacity/ProjectedOpacity.h) of the shell frame: one ray per pixel
// through every visible cell, on one host thread, for the box's cubes as tets (6 per cube, the tet
// box), as hexahedra (affine here, so 6 tets each, no octants) or, type 0, as curved hexahedra
// (MakeCurvedHexBox, 20^3 cubes, each in octants of 6 tets: tets of the tet box's size), at 512^2
// (about 85 rays per tet) and at 128^2 (about 5, small tets as in combustor_hex). `ns/ray_tet` is
// per ray and tet the ray meets, the per-tet setup included. Args: VTK type (0: curved hexahedra),
// image side.
void BM_OpticalDepth(benchmark::State& state) {
  const int type = int(state.range(0)), side = int(state.range(1));
  ShellFrame f(ShellTransferFunction(0.3), type == VTK_TETRA ? MakeTetBox(40)
                                           : type == 0       ? bench::MakeCurvedHexBox(20)
                                                             : bench::MakeCellKindBox(40, type));
  f.view = ShellFrame::CornerView(f.mesh, side);
  OpticalDepthStats stats;
  int64_t rays = 0;
  const double cpu0 = ProcessCpuSeconds();
  for (auto _ : state) {
    OpticalDepthImage image;
    AddOpticalDepth(f.mesh, f.tf, f.view, 1, f.cells.visible, 1, image, &stats);
    benchmark::DoNotOptimize(image.sum.data());
    rays += stats.rays;
  }
  const double cpu = ProcessCpuSeconds() - cpu0;
  state.counters["tets"] = double(stats.cells);
  state.counters["octant_hexes"] = double(stats.hexesRefined);
  state.counters["rays/tet"] = stats.cells ? double(stats.rays) / double(stats.cells) : 0.0;
  state.counters["ns/ray_tet"] = rays ? 1e9 * cpu / double(rays) : 0.0;  // per CPU second
}
BENCHMARK(BM_OpticalDepth)
    ->ArgsProduct({{VTK_TETRA, VTK_HEXAHEDRON, 0}, {128, 512}})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

void BM_PassAveraging(benchmark::State& state) {
  const size_t pixels = 512 * 512;
  const int passes = 16;
  std::vector<uint64_t> fragments(pixels * passes);
  for (size_t i = 0; i < fragments.size(); ++i) fragments[i] = (i % 3 == 0) ? ~0ull : (3ull << 62) | (0xBF800000ull << 30) | (i & 0x3FFFFFFF);
  PassAverager averager(pixels, {0, 0, 0});
  for (auto _ : state) averager.Add(fragments.data(), passes, 0);
  state.SetItemsProcessed(state.iterations() * int64_t(pixels) * passes);
}
BENCHMARK(BM_PassAveraging)->Unit(benchmark::kMillisecond);

// The composite's local step as the reduce-scatter does it: an empty tile, then the minimum with each
// of the P received copies of a 512x512 tile of 16 passes (per rank: 1/P of it).
void BM_MinZMerge(benchmark::State& state) {
  const int copies = int(state.range(0));
  const size_t n = 512 * 512 * 16 / size_t(copies);
  std::vector<uint64_t> in(n * size_t(copies)), out(n);
  for (size_t i = 0; i < in.size(); ++i) in[i] = (i * 0x9E3779B97F4A7C15ull) >> 3;
  for (auto _ : state) {
    std::fill(out.begin(), out.end(), kEmptyFragment);
    for (int k = 0; k < copies; ++k) MinInto(in.data() + size_t(k) * n, n, out.data());
    benchmark::DoNotOptimize(out.data());
  }
  state.SetBytesProcessed(state.iterations() * int64_t(in.size() * sizeof(uint64_t)));
}
BENCHMARK(BM_MinZMerge)->Arg(2)->Arg(4)->Arg(16)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace pbvr

BENCHMARK_MAIN();
