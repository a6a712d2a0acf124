// A hexahedron's or tetrahedron's thinning majorant that follows tau~ along the field instead of
// holding its largest value: t(s) = t0 + slope (s - lo) >= tau~(s) |det J|max over the cell's range
// [lo, hi]. The field is trilinear in the reference cube (linear in the tet), s(xi) = sum_k N_k(xi)
// s_k, so t(s(xi)) = sum_k N_k(xi) t(s_k): the candidates' density is a mixture of the 8 corner
// products (the 4 vertex-weighted densities), drawn exactly (GenerateProject.cl's
// LinearMajorantLanes, TetraLineLanes), and its mass is the mean of the t(s_k) times the reference
// element's volume. On a cell across a ramp of tau~ the constant bound tau_max |J|max thins away
// half the candidates; the line keeps most of them.
#pragma once

namespace pbvr {

class TransferFunction;

struct LinearMajorant {
  float t0 = 0, slope = 0;  // slope 0: not used (the constant bound serves)
  double mass = 0;          // integral of t(s(xi)) over the reference element: its volume x the mean of t(s_k)
};

// The line over [lo, hi] (lo, hi: min and max of s[0..8)) for a hexahedron of |det J| bound jBound:
// the chord of tau~ from lo to hi, raised by the most tau~ rises above it at a breakpoint inside, and
// by a relative margin of float rounding. Returned with slope 0 where it would save less than
// kMinLineGain of the constant bound's mass tauMax * jBound.
LinearMajorant HexLinearMajorant(const TransferFunction& tf, const float s[8], float lo, float hi, double jBound,
                                 double tauMax);

// The same over `nodes` node values s (8: a hexahedron; 4: a tetrahedron, jBound its |det J|), its
// mass over a reference element of volume referenceVolume, slope 0 where it saves less than minGain.
LinearMajorant LinearMajorantOver(const TransferFunction& tf, const float* s, int nodes, float lo, float hi,
                                  double jBound, double tauMax, double referenceVolume, double minGain);

constexpr double kMinLineGain = 0.03;
// A tetrahedron's line costs its candidates more (a Beta(3, 2) inversion) than a hexahedron's, whose
// sampling is costly anyway: it takes one only where it saves this much.
constexpr double kMinTetLineGain = 0.25;

// Whether a cell may take a line: a hexahedron sampled as one (`sampledKind`, not a pyramid) or a
// tetrahedron, whose field is at its nodes (whose node values the caller then gathers).
bool MayTakeLinearMajorant(int sampledKind, bool cellScalars);

// The line a cell takes, if any (MayTakeLinearMajorant, and a gain of kMinLineGain, a tetrahedron's
// kMinTetLineGain); else slope 0.
// CellSetup and the rank split both ask this.
LinearMajorant CellLinearMajorant(const TransferFunction& tf, int sampledKind, bool cellScalars, const float s[8],
                                  float lo, float hi, double jBound, double tauMax);

}  // namespace pbvr
