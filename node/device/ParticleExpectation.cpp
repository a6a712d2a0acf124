#include "node/device/ParticleExpectation.h"

#include <algorithm>
#include <cmath>

#include "node/device/NearRefinement.h"
#include "node/model/CountIntegral.h"

namespace pbvr {
namespace {

// w at x (partition coordinates): 0 in front of the near plane or off the image.
double WeightAt(const device::ViewParams& view, const double x[3]) {
  const float xf[3] = {float(x[0]), float(x[1]), float(x[2])};
  const device::Projection p = device::ProjectPoint(&view, xf);
  if (device::SplatPixel(&view, p) < 0) return 0;
  if (!view.perspective) return 1;
  double v[3], z = 0, r2 = 0;
  for (int k = 0; k < 3; ++k) {
    v[k] = x[k] - view.eye[k];
    z += v[k] * view.dir[k];
    r2 += v[k] * v[k];
  }
  return std::sqrt(r2) / (z * z * z);
}

struct Range {
  double lo = 0, hi = 0;  // least and largest weight over the cell (lo 0: not wholly on the image)
  bool inside = false;
  bool valid = false;  // every vertex beyond the near plane
};

Range WeightRange(const device::ViewParams& view, const device::VertexView* w, int n, double wMax) {
  double zMax = 0, x0 = INFINITY, x1 = -INFINITY, y0 = INFINITY, y1 = -INFINITY;
  bool valid = true;
  for (int i = 0; i < n; ++i) {
    valid = valid && w[i].valid;
    zMax = std::max(zMax, double(w[i].depth));
    x0 = std::min(x0, double(w[i].sx));
    x1 = std::max(x1, double(w[i].sx));
    y0 = std::min(y0, double(w[i].sy));
    y1 = std::max(y1, double(w[i].sy));
  }
  Range r;
  r.valid = valid;
  r.hi = wMax;
  r.inside = valid && x0 >= 0 && y0 >= 0 && x1 <= view.width && y1 <= view.height;
  if (!r.inside) return r;
  if (!view.perspective) {
    r.lo = 1;
    return r;
  }
  // In the hull of the vertices z <= zMax, and |v| / z = sqrt(1 + d^2 / k^2), d the distance of the
  // projection from the image centre, which lies in the vertices' screen box.
  const double k2 = double(view.pixelScale) * view.pixelScale;
  const double dx = std::max({x0 - view.halfW, view.halfW - x1, 0.0});
  const double dy = std::max({y0 - view.halfH, view.halfH - y1, 0.0});
  r.lo = std::sqrt(1 + (dx * dx + dy * dy) / k2) / (zMax * zMax);
  return r;
}

// The rule at the distinct nodes pulled towards the tau~ centroid by gamma: 4 points at 1/sqrt(5)
// on a tet, 8 at 1/sqrt(3) on a box (2x2x2 Gauss), 6 at 1/2 on a wedge.
double NodeRule(const device::ViewParams& view, uint8_t kind, const float* v, int n, const float* tau) {
  float centre[3];
  TauCentroid(kind, v, n, tau, centre);
  const double gamma = kind == PBVR_KIND_TETRA ? 0.4472135954999579 : kind == PBVR_KIND_WEDGE ? 0.5 : 0.5773502691896258;
  double sum = 0;
  int points = 0;
  for (int i = 0; i < n; ++i) {
    bool repeated = false;
    for (int j = 0; j < i && !repeated; ++j)
      repeated = v[3 * i] == v[3 * j] && v[3 * i + 1] == v[3 * j + 1] && v[3 * i + 2] == v[3 * j + 2];
    if (repeated) continue;
    double y[3];
    for (int k = 0; k < 3; ++k) y[k] = centre[k] + gamma * (double(v[3 * i + k]) - centre[k]);
    sum += WeightAt(view, y);
    ++points;
  }
  return sum / points;
}

double MeanTauAtNodes(const float* tau, int n) {
  double sum = 0;
  for (int i = 0; i < n; ++i) sum += tau[i];
  return sum / n;
}

// The tau~-weighted mean weight over a cell (nodes v, tau~ at them), splitting to `levels` more.
double MeanWeight(const device::ViewParams& view, uint8_t kind, const float* v, int n, const float* tau, int levels) {
  device::VertexView w[8];
  for (int i = 0; i < n; ++i) w[i] = device::ViewOfVertex(&view, &v[3 * i]);
  float wMax = 0;
  if (!device::CellViewBoundOf(&view, w, n, &wMax)) return 0;
  const Range r = WeightRange(view, w, n, wMax);
  // Split where the weight varies much, or across the near plane; a cell across the image's edge
  // only takes the rule (its points off the image weigh 0).
  const bool split = r.valid ? r.inside && r.hi > kSplitWeight * r.lo : true;
  if (levels == 0 || !split) return NodeRule(view, kind, v, n, tau);
  double sum = 0, weights = 0;
  for (int d = 0; d < 8; ++d) {
    float cv[24], ct[8];
    NearChild(kind, v, tau, d, cv, ct);
    const double t = MeanTauAtNodes(ct, n);  // children of equal volume (tets; boxes of a parallelepiped)
    weights += t;
    if (t > 0) sum += t * MeanWeight(view, kind, cv, n, ct, levels - 1);
  }
  return weights > 0 ? sum / weights : 0;
}

}  // namespace

CellParticles ExpectedCellParticles(const device::ViewParams& view, const MeshPartition& mesh, uint32_t c,
                                    const device::VertexView* w, int n, float wMax, const TransferFunction& tf,
                                    float tauIntegral) {
  CellParticles p;
  float v[24], tau[8];
  mesh.CellPoints(c, v);
  const float* s = mesh.Scalars();
  float sv[8];
  for (int i = 0; i < n; ++i) {
    sv[i] = s[mesh.cellScalars ? size_t(c) : size_t(mesh.connectivity[size_t(mesh.offsets[c] + i)])];
    tau[i] = float(std::max(0.0, tf.Tau(sv[i])));
  }
  const uint8_t kind = mesh.kinds[c];
  const double integral =
      double(view.pixelScale) * view.pixelScale *
      (tauIntegral >= 0 ? double(tauIntegral)
       : kind == PBVR_KIND_TETRA
           ? device::TetraAbsDetJ(v) / 6.0 * 0.25 * (double(tau[0]) + tau[1] + tau[2] + tau[3])  // as ApproximateTauIntegral
           : ApproximateTauIntegral(tf, kind, v, mesh.cellScalars ? nullptr : sv, sv[0]));
  if (!(integral > 0) || !std::isfinite(integral)) return p;
  const Range r = WeightRange(view, w, n, wMax);
  const double hi = integral * r.hi, lo = integral * r.lo;
  p.hi = float(hi);
  p.lo = float(lo);
  double mean;
  if (r.inside && r.hi <= kFlatWeight * r.lo) {
    float centroid[3];
    TauCentroid(kind, v, n, tau, centroid);
    const double x[3] = {centroid[0], centroid[1], centroid[2]};
    mean = view.perspective ? WeightAt(view, x) : 1.0;
    if (mean == 0) mean = r.lo;  // the centroid rounded off the image's edge
  } else {
    mean = MeanWeight(view, kind, v, n, tau, kMaxWeightLevels);
  }
  p.mean = float(std::clamp(integral * mean, lo, hi));
  return p;
}

}  // namespace pbvr
