#include "node/model/LinearMajorant.h"

#include <algorithm>
#include <cmath>

#include "node/device/DeviceMath.h"
#include "node/model/TransferFunction.h"

namespace pbvr {

LinearMajorant LinearMajorantOver(const TransferFunction& tf, const float* s, int nodes, float lo, float hi,
                                  double jBound, double tauMax, double referenceVolume, double minGain) {
  LinearMajorant none;
  if (!(hi > lo) || !(jBound > 0) || !(tauMax > 0)) return none;
  const double a = lo, b = hi, ta = tf.Tau(a), tb = tf.Tau(b);
  const double slope = (tb - ta) / (b - a);
  if (!std::isfinite(slope) || slope == 0) return none;
  // tau~ is piecewise linear: the chord falls below it only at its breakpoints inside (lo, hi).
  const std::vector<float>& xs = tf.Tables().tauS;
  const std::vector<float>& ys = tf.Tables().tauV;
  double lift = 0;
  for (auto it = std::upper_bound(xs.begin(), xs.end(), lo); it != xs.end() && *it < hi; ++it)
    lift = std::max(lift, double(ys[size_t(it - xs.begin())]) - (ta + slope * (double(*it) - a)));
  // Rounding: the kernel evaluates t0 + slope (s - lo) in float, and tau~ in float at s in float.
  const double margin = 1e-5 * (ta + lift + std::abs(slope) * (b - a));
  const double t0 = (ta + lift + margin) * jBound, k = slope * jBound;
  double mean = 0;
  for (int i = 0; i < nodes; ++i) mean += std::max(0.0, t0 + k * (double(s[i]) - a));
  mean /= nodes;
  if (!(mean < (1 - minGain) * tauMax * jBound)) return none;
  LinearMajorant m;
  m.t0 = float(t0 * (1 + 1e-6));  // float rounding of t0 and slope never lowers the line
  m.slope = float(k);
  if (m.slope == 0) return none;
  for (int i = 0; i < nodes; ++i) {  // the mass as the kernel's node weights give it
    m.mass += std::max(0.0, double(m.t0) + double(m.slope) * (double(s[i]) - a));
  }
  m.mass *= referenceVolume / nodes;
  return m;
}

LinearMajorant HexLinearMajorant(const TransferFunction& tf, const float s[8], float lo, float hi, double jBound,
                                 double tauMax) {
  return LinearMajorantOver(tf, s, 8, lo, hi, jBound, tauMax, 1.0, kMinLineGain);
}

bool MayTakeLinearMajorant(int sampledKind, bool cellScalars) {
  return (sampledKind == PBVR_KIND_HEXAHEDRON || sampledKind == PBVR_KIND_TETRA) && !cellScalars;
}

LinearMajorant CellLinearMajorant(const TransferFunction& tf, int sampledKind, bool cellScalars, const float s[8],
                                  float lo, float hi, double jBound, double tauMax) {
  if (!MayTakeLinearMajorant(sampledKind, cellScalars)) return {};
  if (sampledKind == PBVR_KIND_TETRA)  // t(s(b)) = sum_k b_k t(s_k): the mass is the mean over the reference tet
    return LinearMajorantOver(tf, s, 4, lo, hi, jBound, tauMax, 1.0 / 6.0, kMinTetLineGain);
  return HexLinearMajorant(tf, s, lo, hi, jBound, tauMax);
}

}  // namespace pbvr
