// The reference ray caster: the emission-absorption integral of the transfer function's tau~ and
// colour tables along exact rays through the mesh, for measuring PBVR's error (eq. 17 of the paper).
// Same camera as PBVR (device::ViewParams, VTK semantics): pixel (i, j), row 0 at the top, is hit at
// a = (i + 0.5 - W/2) / pixelScale, b = (H/2 - (j + 0.5)) / pixelScale; perspective rays leave the eye
// along dir + a right + b up and count only where view depth >= nearZ (as PBVR drops nearer
// particles); parallel rays run along dir through eye + a right + b up, over the whole line.
#pragma once
#include <array>
#include <cstdint>

#include "common/Image.h"
#include "node/device/DeviceMath.h"
#include "node/mesh/MeshPartition.h"
#include "node/model/TransferFunction.h"

namespace pbvr {

struct RayCastStats {
  int64_t cells = 0, degenerateCells = 0, curvedCells = 0;  // curved: bilinear-faced hexes/wedges
  int64_t rays = 0;
};

// RGB = I + background * T, A = 1 - T per pixel, averaged over raysPerPixelSide^2 stratified rays
// (grid-centred in the pixel: a box filter, like PBVR's pixel footprint; 1 = the centre ray).
// `threads` <= 0: std::thread::hardware_concurrency(). Rows are shared out dynamically; every pixel
// is computed the same way whatever the thread count, so the output is deterministic.
AveragedImage RayCast(const MeshPartition& mesh, const TransferFunction& tf, const device::ViewParams& view,
                      std::array<double, 3> background, int raysPerPixelSide = 1, int threads = 0,
                      RayCastStats* stats = nullptr);

}  // namespace pbvr
