// The particles a cell is expected to emit per pass in a view, before anything is generated (the
// work budget's particle prediction): eq. 8, N = integral of rho dV, with the density of eq. 6 as the
// kernels draw it, rho = k^2 tau~(s(x)) w(x) (ViewParams.h: w = |v| / z^3 in perspective, 1 in
// parallel; 0 off the image and in front of the near plane, where no particle is kept), so
// N = k^2 * (integral of tau~ dV) * (the tau~-weighted mean of w). The integral of tau~ is exact
// (CountIntegral.h). The mean of w:
// - a cell wholly on the image whose weight varies by at most kFlatWeight over it: w at its tau~
//   centroid (TauCentroid), exact for a parallel view, second order in the cell's size over its
//   distance in perspective;
// - else (and with the transfer function given) a rule at the nodes pulled towards that centroid
//   (exact for a quadratic weight over a uniform tet or box), on the cell or, where the weight varies
//   by more than kSplitWeight or the cell crosses the image's edge or the near plane, on its 8
//   children (NearRefinement.h's NearChild) to kMaxWeightLevels levels, weighted by their tau~.
// `lo` and `hi` bound N for sure: the tau~ integral times the least and the largest weight over the
// cell; lo is 0 where part of the cell is off the image or behind the near plane.
#pragma once
#include <cstdint>

#include "node/device/DeviceMath.h"
#include "node/mesh/MeshPartition.h"
#include "node/model/TransferFunction.h"

namespace pbvr {

constexpr double kFlatWeight = 1.05;  // max/min weight over a cell below which its centroid suffices
constexpr double kSplitWeight = 2.0;  // ... above which the cell is split for the rule
constexpr int kMaxWeightLevels = 2;

struct CellParticles {
  double mean = 0, lo = 0, hi = 0;
};

// Cell c of `mesh` seen as w[0..n) (CellView.h), in view with weight bound wMax (CellViewBoundOf),
// tau~ integral `tauIntegral` and tau~ centroid `centroid` (partition coordinates). `tf` (may be
// null: tau~ taken as uniform over the cell) weights the rule's children.
CellParticles ExpectedCellParticles(const device::ViewParams& view, const MeshPartition& mesh, uint32_t c,
                                    const device::VertexView* w, int n, float wMax, float tauIntegral,
                                    const float* centroid, const TransferFunction* tf);

}  // namespace pbvr
