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
device::ViewParams MakeViewParams(const CameraSpec& camera, int width, int height,
                                  const std::array<double, 3>& origin, double scale = 1.0);

}  // namespace pbvr
