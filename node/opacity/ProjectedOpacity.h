// Each pixel's exact PBVR opacity, without particles: the optical depth of the pixel's frustum,
// Lambda = the pixel-box mean of the ray integral of tau~, summed over the cells in any order.
// In every pass the particles in a pixel's frustum are a Poisson process whose mean count is
// Lambda (docs/scene.md, Density), so the pass covers the pixel with probability 1 - exp(-Lambda):
// the opacity that the passes only estimate, with variance alpha(1-alpha)/L. Knowing it, a frame
// needs its passes only for the colour of the covered pixels (compositor/OpacityCorrection.h).
#pragma once
#include <cstdint>
#include <vector>

#include "common/OpticalDepthImage.h"
#include "node/device/DeviceMath.h"
#include "node/mesh/MeshPartition.h"
#include "node/model/TransferFunction.h"

namespace pbvr {

struct OpticalDepthStats {
  int64_t cells = 0, rays = 0;  // tets on the image (cells' parts included), and the rays that met them
  int64_t hexesRefined = 0;     // hexahedra split into octants first (not nearly affine)
};

// Adds the optical depth of `cells` (of `mesh`, local units, field `mesh.Scalars()`, tau~ of `tf`
// in the same units) to `out` (sized to the view's image on first use), with `raysPerSide`^2 rays
// per pixel at the centres of its sub-pixels, through the view's camera and from its near plane,
// as the reference ray caster places them; on `threads` host threads. Each ray's integral through
// a tetrahedron is exact for its linear field and the piecewise-linear tau~; hexahedra (pyramids
// among them) and wedges are split into tets with the linear interpolant of their nodes, a
// hexahedron first into octants unless it is nearly affine. A cell with a NaN value adds nothing
// (its particles are dropped).
void AddOpticalDepth(const MeshPartition& mesh, const TransferFunction& tf, const device::ViewParams& view,
                     int raysPerSide, const std::vector<uint32_t>& cells, int threads, OpticalDepthImage& out,
                     OpticalDepthStats* stats = nullptr);

// The tets AddOpticalDepth integrates cell c of `mesh` through: 1 for a tet, 3 for a wedge, 6 for a
// hexahedron (a pyramid among them), 48 for one far from affine (its 8 octants'). With the rays,
// what the pass costs per cell (node/mesh/WorkBalance.h).
int OpacityTetsOf(const MeshPartition& mesh, size_t c);

}  // namespace pbvr
