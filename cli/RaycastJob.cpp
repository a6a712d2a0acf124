#include "cli/RaycastJob.h"

#include <chrono>
#include <cstdio>
#include <thread>

#include "compositor/ImageWriter.h"
#include "node/scene/Camera.h"
#include "node/mesh/MeshReader.h"
#include "node/model/LocalUnits.h"
#include "node/reference/RayCaster.h"
#include "node/model/TransferFunction.h"

namespace pbvr {
namespace {

double Now() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

}  // namespace

void RunRaycast(const Scene& scene, const std::string& output, int raysPerPixelSide, int threads) {
  const double start = Now();
  MeshPartition mesh = ReadMesh(scene.meshPath, scene.field);
  SetOrigin(mesh, mesh.origin, LengthScaleOf(mesh.bounds));
  const FieldFrame fieldFrame = FieldFrameOf(scene.transferFunction, mesh.scalarRange[0], mesh.scalarRange[1]);
  NormaliseField(mesh, fieldFrame);  // local units, as the renderer's (node/model/LocalUnits.h)
  const TransferFunction tf(LocalTransferFunction(scene.transferFunction, mesh.scale, fieldFrame), 0, 1,
                            mesh.HasColorField() ? std::optional(mesh.colorScalarRange) : std::nullopt);
  const CameraSpec camera = scene.camera ? *scene.camera : FitCamera(mesh.bounds);
  const device::ViewParams view =
      MakeViewParams(camera, scene.width, scene.height, mesh.origin, mesh.bounds, mesh.scale);
  if (threads <= 0) threads = int(std::max(1u, std::thread::hardware_concurrency()));
  const double setup = Now();
  RayCastStats stats;
  const AveragedImage image = RayCast(mesh, tf, view, scene.background, raysPerPixelSide, threads, &stats);
  const double cast = Now();
  WriteImage(image, output);
  std::fprintf(stderr,
               "pbvr raycast: %s %dx%d, %d ray(s) per pixel, %d threads, %lld cells (%lld degenerate, %lld curved), "
               "read %.3f s, ray cast %.3f s (%.1f k rays/s)\n",
               output.c_str(), scene.width, scene.height, raysPerPixelSide * raysPerPixelSide, threads,
               (long long)stats.cells, (long long)stats.degenerateCells, (long long)stats.curvedCells, setup - start,
               cast - setup, cast > setup ? stats.rays / (cast - setup) * 1e-3 : 0.0);
}

}  // namespace pbvr
