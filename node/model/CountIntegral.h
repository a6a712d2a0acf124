// The expected particle count's camera-independent part: the integral of tau~(s(x)) over a cell.
// Multiplied by the projection's density factor it gives N = integral of rho dV (eqs. 6 and 8).
#pragma once
#include <cstdint>

#include "node/model/TransferFunction.h"

namespace pbvr {

// Mean of tau~ over a tetrahedron whose linear field has vertex values s0..s3. Exact for the
// piecewise-linear tau~ (the distribution of a linear field over a tet is a quadratic B-spline; each
// piece times a linear tau~ piece is cubic, integrated exactly); stable for coincident values.
double MeanTauOverTetrahedron(const TransferFunction& tf, double s0, double s1, double s2, double s3);

// Integral of tau~(s(x)) dV over one cell of kind (tet/hex/wedge, kernel node order), vertices
// v[3*i+k] and vertex field values sv (or nullptr with constant value cellValue for cell data).
// Tets use MeanTauOverTetrahedron; hexes and wedges an adaptive Gauss rule that is exact on every
// sub-box whose field range holds no breakpoint of tau~. Always finite and >= 0.
double IntegrateTauOverCell(const TransferFunction& tf, uint8_t kind, const float* v, const float* sv,
                            double cellValue);

// The same integral by a fixed rule: |det J| / 6 times the mean of tau~ at the nodes on a tet,
// 2x2x2 Gauss of tau~(s) |det J| on hexes and wedges. Exact where tau~ is linear over the cell's
// field range (as IntegrateTauOverCell's fast path); else it errs by tau~'s curvature over that
// range (the nodal mean is the trapezoid rule's: it overestimates where tau~ is convex). A few
// evaluations per cell: the work budget's prediction, where eq. 9 rounding does not need the exact one.
double ApproximateTauIntegral(const TransferFunction& tf, uint8_t kind, const float* v, const float* sv,
                              double cellValue);

// Where tau~ is centred in a cell of `kind` with n nodes v[3*i+k] and tau~ tauAt[i] at its nodes:
// the centroid c of the nodes moved towards their tau~-weighted mean x_tau, c + beta (x_tau - c),
// which is the exact first moment (integral of tau~ x dV / integral of tau~ dV) where tau~ is
// linear over a tet (beta = 1/5) or trilinear over a parallelepiped hex (beta = 1/3); wedges take
// 3/10 (1/4 across the triangle, 1/3 along it), and kinks of tau~ inside the cell's range make it
// an estimate. The node centroid where tau~ is 0 at every node.
void TauCentroid(uint8_t kind, const float* v, int n, const float* tauAt, float out[3]);

}  // namespace pbvr
