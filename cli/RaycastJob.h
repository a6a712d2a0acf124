// `pbvr raycast`: the reference image of a scene by exact ray casting (node/reference/RayCaster.h), set up
// exactly as a render (mesh, transfer function over the field range, camera fit, view).
#pragma once
#include <string>

#include "node/scene/Scene.h"

namespace pbvr {

// Reads the mesh, ray casts with raysPerPixelSide^2 rays per pixel on `threads` threads (<= 0: all
// cores), writes `output` (.exr .png .tif) and prints one summary line with the seconds to stderr.
void RunRaycast(const Scene& scene, const std::string& output, int raysPerPixelSide, int threads);

}  // namespace pbvr
