// The particles a cell is expected to emit per pass in a view, before anything is generated (the
// work budget's particle prediction): eq. 8, N = integral of rho dV, with the density of eq. 6 as the
// kernels draw it, rho = k^2 tau~(s(x)) w(x) (ViewParams.h: w = |v| / z^3 in perspective, 1 in
// parallel; 0 off the image and in front of the near plane, where no particle is kept), so
// N = k^2 * (integral of tau~ dV) * (the tau~-weighted mean of w). The integral of tau~ is exact
// where CellSetup has it (eq. 9 rounding), else by a fixed rule at the nodes, exact where tau~ is linear
// over the cell's range (CountIntegral.h's ApproximateTauIntegral). The mean of w:
// - a cell wholly on the image whose weight varies by at most kFlatWeight over it: w at its tau~
//   centroid (TauCentroid), exact for a parallel view, second order in the cell's size over its
//   distance in perspective;
// - else a rule at the nodes pulled towards that centroid
//   (exact for a quadratic weight over a uniform tet or box), on the cell or, where the weight varies
//   by more than kSplitWeight or the cell crosses the near plane, on its 8
//   children (NearRefinement.h's NearChild) to kMaxWeightLevels levels, weighted by their tau~.
// `lo` and `hi` bound N for sure given the integral of tau~: it times the least and the largest weight
// over the cell; lo is 0 where part of the cell is off the image or behind the near plane. All of it
// runs in the plan (per view, for the cells in view), so the cell tables hold nothing more.
#pragma once
#include <cstdint>

#include "node/device/DeviceMath.h"
#include "node/mesh/MeshPartition.h"
#include "node/model/TransferFunction.h"

namespace pbvr {

constexpr double kFlatWeight = 1.25;  // max/min weight over a cell below which its centroid suffices
constexpr double kSplitWeight = 2.0;  // ... above which the cell is split for the rule
constexpr int kMaxWeightLevels = 2;

struct CellParticles {
  float mean = 0, lo = 0, hi = 0;
};

// Cell c of `mesh` seen as w[0..n) (CellView.h), in view with weight bound wMax (CellViewBoundOf),
// for transfer function `tf`. The integral of tau~: `tauIntegral` where given (>= 0: CellSetup's,
// exact), else ApproximateTauIntegral (CountIntegral.h), computed here from the cell's nodes.
CellParticles ExpectedCellParticles(const device::ViewParams& view, const MeshPartition& mesh, uint32_t c,
                                    const device::VertexView* w, int n, float wMax, const TransferFunction& tf,
                                    float tauIntegral = -1.0f);

}  // namespace pbvr
