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

}  // namespace pbvr
