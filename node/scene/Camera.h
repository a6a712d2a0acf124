// Resolves the scene's camera (or fits one to the mesh bounds) into the kernels' ViewParams.
#pragma once
#include <array>

#include "node/device/DeviceMath.h"
#include "node/scene/Scene.h"

namespace pbvr {

// ParaView-style reset: focal point at the bounds' centre, looking down -z with view_up +y,
// distance = radius / sin(view_angle / 2), parallel scale = radius.
CameraSpec FitCamera(const std::array<double, 6>& bounds);

// World camera -> kernel view relative to `origin` (the partition centre, so float32 keeps its
// precision far from the world origin), lengths in units of `scale` (the mesh's, LocalUnits.h).
// Throws UsageError for a degenerate camera, or one too far from the mesh for float at its scale.
// The near plane follows the data: ClippingRange(camera, dataBounds).nearZ (world bounds).
device::ViewParams MakeViewParams(const CameraSpec& camera, int width, int height,
                                  const std::array<double, 3>& origin, const std::array<double, 6>& dataBounds,
                                  double scale = 1.0);
// Without data bounds: the near plane at 1 % of the focal distance (the rule before clipping
// followed the data; kept for the unit tests of the projection maths).
device::ViewParams MakeViewParams(const CameraSpec& camera, int width, int height,
                                  const std::array<double, 3>& origin, double scale = 1.0);

// The view depths of the near and far planes as vtkRenderer::ResetCameraClippingRange sets them for
// a box of world bounds (perspective; a parallel view clips nothing in front of the eye's plane).
struct ClippingPlanes {
  double nearZ, farZ;
};
ClippingPlanes ClippingRange(const CameraSpec& camera, const std::array<double, 6>& dataBounds);

}  // namespace pbvr
