// Pixel rays -> BVH candidates -> exact cell intervals -> integral over their union, rows shared
// out to std::threads.
#include "node/reference/RayCaster.h"

#include <atomic>
#include <cmath>
#include <exception>
#include <limits>
#include <mutex>
#include <thread>
#include <vector>

#include "node/reference/CellBvh.h"
#include "pbvr/Error.hpp"
#include "node/reference/RayCellInterval.h"
#include "node/reference/RayIntegrator.h"

namespace pbvr {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// The camera of device::ViewParams in double precision.
struct Camera {
  Vec3d eye, dir, right, up;
  double pixelScale, halfW, halfH, nearZ;
  bool perspective;

  explicit Camera(const device::ViewParams& v)
      : eye{v.eye[0], v.eye[1], v.eye[2]}, dir{v.dir[0], v.dir[1], v.dir[2]}, right{v.right[0], v.right[1], v.right[2]},
        up{v.up[0], v.up[1], v.up[2]}, pixelScale(v.pixelScale), halfW(v.halfW), halfH(v.halfH), nearZ(v.nearZ),
        perspective(v.perspective != 0) {}

  // The ray through image point (x right, y down; pixel centres at +0.5).
  Ray Through(double x, double y) const {
    const double a = (x - halfW) / pixelScale, b = (halfH - y) / pixelScale;
    Ray r;
    if (perspective) {
      Vec3d raw;
      for (int k = 0; k < 3; ++k) raw[k] = dir[k] + a * right[k] + b * up[k];
      r.origin = eye;
      r.dir = Unit(raw);
      const double cosine = r.dir[0] * dir[0] + r.dir[1] * dir[1] + r.dir[2] * dir[2];
      r.tMin = nearZ / cosine;  // view depth t cos(phi) >= nearZ
      r.tMax = kInf;
    } else {
      for (int k = 0; k < 3; ++k) r.origin[k] = eye[k] + a * right[k] + b * up[k];
      r.dir = Unit(dir);
      r.tMin = -kInf;
      r.tMax = kInf;
    }
    return r;
  }

  static Vec3d Unit(const Vec3d& v) {
    const double n = std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
    return {v[0] / n, v[1] / n, v[2] / n};
  }
};

// Everything a worker reads: shared, immutable.
struct Caster {
  const MeshPartition& mesh;
  std::vector<CellShape> shapes;
  CellBvh bvh;
  RayIntegrator integrator;
  Camera camera;

  // Scratch of one thread.
  struct Scratch {
    std::vector<int64_t> candidates;
    std::vector<Interval> intervals;
    std::vector<RaySegment> segments;
  };

  Radiance Trace(const Ray& ray, Scratch& s) const {
    s.candidates.clear();
    bvh.Query(ray.origin, ray.dir, ray.tMin, ray.tMax, s.candidates);
    s.segments.clear();
    for (int64_t cell : s.candidates) {
      s.intervals.clear();
      AppendRayCellIntervals(GatherCell(mesh, cell), shapes[cell], ray, s.intervals);
      for (const Interval& iv : s.intervals)
        if (iv.t1 > ray.tMin && iv.t0 < ray.tMax) s.segments.push_back({iv.t0, iv.t1, cell});
    }
    return integrator.Integrate(ray, s.segments);
  }
};

std::vector<CellShape> ClassifyCells(const MeshPartition& mesh, std::vector<int64_t>& used, RayCastStats& st) {
  std::vector<CellShape> shapes(mesh.CellCount());
  for (int64_t c = 0; c < mesh.CellCount(); ++c) {
    shapes[c] = ClassifyCell(GatherCell(mesh, c));
    if (shapes[c] == CellShape::kDegenerate) ++st.degenerateCells;
    else used.push_back(c);
    if (shapes[c] == CellShape::kCurved) ++st.curvedCells;
  }
  return shapes;
}

}  // namespace

AveragedImage RayCast(const MeshPartition& mesh, const TransferFunction& tf, const device::ViewParams& view,
                      std::array<double, 3> background, int raysPerPixelSide, int threads, RayCastStats* stats) {
  if (raysPerPixelSide < 1) throw UsageError("--rays-per-pixel: must be >= 1");
  if (view.width <= 0 || view.height <= 0) throw UsageError("raycast: image size must be positive");
  RayCastStats st;
  st.cells = mesh.CellCount();
  std::vector<int64_t> used;
  std::vector<CellShape> shapes = ClassifyCells(mesh, used, st);
  const Caster caster{mesh, std::move(shapes), CellBvh(mesh, used), RayIntegrator(mesh, tf), Camera(view)};

  const int W = view.width, H = view.height, n = raysPerPixelSide;
  AveragedImage image{W, H, std::vector<float>(size_t(W) * H * 4)};
  std::atomic<int> nextRow{0};
  std::exception_ptr failure;
  std::mutex failureMutex;
  auto work = [&] {
    Caster::Scratch scratch;
    try {
      for (int j = nextRow++; j < H; j = nextRow++)
        for (int i = 0; i < W; ++i) {
          double rgba[4] = {0, 0, 0, 0};
          for (int q = 0; q < n; ++q)
            for (int p = 0; p < n; ++p) {
              const Ray ray = caster.camera.Through(i + (p + 0.5) / n, j + (q + 0.5) / n);
              const Radiance r = caster.Trace(ray, scratch);
              for (int k = 0; k < 3; ++k) rgba[k] += r.emission[k] + background[k] * r.transmittance;
              rgba[3] += 1.0 - r.transmittance;
            }
          float* px = &image.rgba[(size_t(j) * W + i) * 4];
          for (int k = 0; k < 4; ++k) px[k] = static_cast<float>(rgba[k] / (n * n));
        }
    } catch (...) {
      std::lock_guard<std::mutex> lock(failureMutex);
      if (!failure) failure = std::current_exception();
      nextRow = H;
    }
  };
  if (threads <= 0) threads = int(std::max(1u, std::thread::hardware_concurrency()));
  threads = std::min(threads, H);
  std::vector<std::thread> pool;
  for (int t = 1; t < threads; ++t) pool.emplace_back(work);
  work();
  for (std::thread& t : pool) t.join();
  if (failure) std::rethrow_exception(failure);
  st.rays = int64_t(W) * H * n * n;
  if (stats) *stats = st;
  return image;
}

}  // namespace pbvr
