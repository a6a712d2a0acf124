// Balances particle work: each visible, in-view cell becomes one or more work items, each a range of
// at most kCandidatesPerItem of its candidate indices (sized from the expected count plus a tail
// margin; the last range is open so no candidate is lost). Cells outside the view are dropped here.
// The plan holds work items, never subdivided children.
#pragma once
#include <cstdint>
#include <vector>

#include "node/model/CellSetup.h"
#include "node/device/DeviceMath.h"
#include "node/mesh/MeshPartition.h"
#include "node/scene/Scene.h"
#include "node/model/TransferFunction.h"

namespace pbvr {

constexpr uint32_t kCandidatesPerItem = 256;
constexpr uint32_t kChildrenPerItem = 64;

struct WorkPlan {
  std::vector<uint32_t> cell, first, last;  // one entry per work item
  std::vector<float> wMax;                   // per work item: the cell's perspective weight bound
  uint64_t cellsOutsideView = 0;
  double expectedCandidatesPerPass = 0;
  // Expected particles per pass of the planned cells (ParticleExpectation.h), and sure bounds on them.
  double expectedParticlesPerPass = 0, particlesPerPassLo = 0, particlesPerPassHi = 0;
  // Work items the view calls for; past kMaxPlanEntries none are stored (overflow): such a frame is
  // refused by the work budget before it renders.
  uint64_t entriesNeeded = 0;
  bool overflow = false;
};

constexpr uint64_t kMaxPlanEntries = uint64_t(1) << 28;

// subdivide > 0: a tet's work items are ranges of its 8^subdivide children instead (at most
// kChildrenPerItem each, and more when its expected candidates call for it).
// `replaced` (per cell, optional): cells left out, whose refined children are planned apart
// (NearRefinement.h). `tf` (optional): the transfer function of `cells`; with it the plan predicts
// the particles too (ParticleExpectation.h), else expectedParticlesPerPass and its bounds are 0.
WorkPlan PlanWork(const MeshPartition& mesh, const CellSetup& cells, const device::ViewParams& view,
                  CountMode mode, int subdivide, const std::vector<uint8_t>* replaced = nullptr,
                  const TransferFunction* tf = nullptr);

}  // namespace pbvr
