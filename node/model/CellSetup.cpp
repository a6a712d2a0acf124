#include "node/model/CellSetup.h"

#include <algorithm>
#include <cmath>

#include "node/model/CountIntegral.h"
#include "node/model/LinearMajorant.h"
#include "node/device/DeviceMath.h"
#include "node/model/MortonOrder.h"
#include "common/ParallelFor.h"

namespace pbvr {
namespace {

struct CellVertices {
  float v[24];
  float s[8];
  int n;
};

CellVertices Gather(const MeshPartition& mesh, int64_t c) {
  CellVertices cv{};
  cv.n = NodesOf(mesh.kinds[c]);
  const int64_t o = mesh.offsets[c];
  for (int i = 0; i < cv.n; ++i) {
    const int32_t p = mesh.connectivity[o + i];
    for (int k = 0; k < 3; ++k) cv.v[3 * i + k] = mesh.points[3 * p + k];
    cv.s[i] = mesh.Scalars()[mesh.cellScalars ? c : p];
  }
  return cv;
}

// Whether the colour field is NaN at one of cell c's nodes (or the cell), making its colour NaN.
bool ColourTouchesNan(const MeshPartition& mesh, int64_t c) {
  if (!mesh.HasColorField()) return false;
  if (mesh.colorCellScalars) return std::isnan(mesh.colorScalars[size_t(c)]);
  for (int64_t o = mesh.offsets[size_t(c)]; o < mesh.offsets[size_t(c) + 1]; ++o)
    if (std::isnan(mesh.colorScalars[size_t(mesh.connectivity[size_t(o)])])) return true;
  return false;
}

// Orders the cells along the Morton curve of their centroids.
void SortAlongMortonCurve(const MeshPartition& mesh, std::vector<uint32_t>& cells) {
  std::vector<double> centroid(3 * cells.size(), 0.0);
  for (size_t i = 0; i < cells.size(); ++i) {
    const int n = NodesOf(mesh.kinds[cells[i]]);
    const int64_t o = mesh.offsets[cells[i]];
    for (int k = 0; k < n; ++k)
      for (int d = 0; d < 3; ++d) centroid[3 * i + d] += mesh.points[3 * size_t(mesh.connectivity[o + k]) + d] / n;
  }
  const std::vector<size_t> order = MortonOrder(centroid);
  std::vector<uint32_t> sorted(cells.size());
  for (size_t i = 0; i < order.size(); ++i) sorted[i] = cells[order[i]];
  cells.swap(sorted);
}

// The box (xmin, xmax, ymin, ymax, zmin, zmax; partition coordinates) of each run of kVisibleChunk
// consecutive cells.
std::vector<std::array<float, 6>> RunBounds(const MeshPartition& mesh, const std::vector<uint32_t>& cells) {
  std::vector<std::array<float, 6>> runs((cells.size() + kVisibleChunk - 1) / kVisibleChunk);
  ParallelFor(int64_t(runs.size()), [&](int64_t begin, int64_t end) {
    for (int64_t k = begin; k < end; ++k) {
      std::array<float, 6> box{INFINITY, -INFINITY, INFINITY, -INFINITY, INFINITY, -INFINITY};
      for (size_t i = size_t(k) * kVisibleChunk; i < std::min(cells.size(), size_t(k + 1) * kVisibleChunk); ++i) {
        const int n = NodesOf(mesh.kinds[cells[i]]);
        const int64_t o = mesh.offsets[cells[i]];
        for (int j = 0; j < n; ++j)
          for (int d = 0; d < 3; ++d) {
            const float x = mesh.points[3 * size_t(mesh.connectivity[o + j]) + d];
            box[2 * d] = std::min(box[2 * d], x);
            box[2 * d + 1] = std::max(box[2 * d + 1], x);
          }
      }
      runs[size_t(k)] = box;
    }
  }, 4096 / int64_t(kVisibleChunk));
  return runs;
}

}  // namespace

CellSetup PrepareCells(const MeshPartition& mesh, const TransferFunction& tf, bool withIntegral) {
  return PrepareCells(mesh, ComputeCellRanges(mesh), tf, withIntegral);
}

CellSetup PrepareCells(const MeshPartition& mesh, const CellRanges& ranges, const TransferFunction& tf,
                       bool withIntegral) {
  CellSetup out;
  const int64_t n = mesh.CellCount();
  out.majorant.assign(n, 0.0f);
  out.boundLine.assign(2 * size_t(n), 0.0f);
  if (withIntegral) out.tauIntegral.assign(n, 0.0f);
  enum : uint8_t { kVisible, kCulled, kDegenerate };
  std::vector<uint8_t> state(size_t(n), kCulled);
  out.opaqueRange.assign(size_t(n), 0);
  ParallelFor(n, [&](int64_t begin, int64_t end) {
    for (int64_t c = begin; c < end; ++c) {
      const float lo = ranges.lo[size_t(c)], hi = ranges.hi[size_t(c)];
      if (!tf.MayBeVisible(lo, hi)) continue;  // the range check: all a culled cell costs (NaN: culled)
      if (tf.Nan() == NanMode::kTransparent && ColourTouchesNan(mesh, c)) continue;
      const double tauMax = tf.MaxTau(lo, hi);
      if (!(tauMax > 0)) continue;
      const int kind = mesh.kinds[c];
      // The mesh's part of the majorant (computed once per mesh), else computed here.
      double jBound = 0.0;
      int sampled = kind;
      if (ranges.jacobianBound.size() == size_t(n)) {
        jBound = ranges.jacobianBound[size_t(c)];
        sampled = ranges.samplingKind[size_t(c)];
      } else {
        float v[24];
        mesh.CellPoints(c, v);
        sampled = device::SamplingKind(kind, v);
        jBound = device::SamplingWeightBound(sampled, v);
      }
      if (!(jBound > 0)) { state[c] = kDegenerate; continue; }
      out.majorant[c] = static_cast<float>(tauMax * jBound * device::SamplingVolume(sampled));
      const bool mayTakeLine = MayTakeLinearMajorant(sampled, mesh.cellScalars);
      CellVertices cv{};
      if (mayTakeLine || withIntegral) cv = Gather(mesh, c);  // once for both
      const LinearMajorant line =
          mayTakeLine ? CellLinearMajorant(tf, sampled, false, cv.s, lo, hi, jBound, tauMax) : LinearMajorant{};
      if (line.slope != 0) {
        out.majorant[c] = static_cast<float>(line.mass);
        out.boundLine[2 * size_t(c)] = line.t0;
        out.boundLine[2 * size_t(c) + 1] = line.slope;
      }
      if (withIntegral) {
        out.tauIntegral[c] = static_cast<float>(IntegrateTauOverCell(
            tf, mesh.kinds[c], cv.v, mesh.cellScalars ? nullptr : cv.s, mesh.cellScalars ? cv.s[0] : 0.0));
      }
      out.opaqueRange[size_t(c)] = tf.MinTau(lo, hi) > 0 ? 1 : 0;
      state[c] = kVisible;
    }
  });
  for (int64_t c = 0; c < n; ++c) {
    if (state[c] == kVisible) out.visible.push_back(static_cast<uint32_t>(c));
    out.culledByTransferFunction += state[c] == kCulled;
    out.degenerate += state[c] == kDegenerate;
  }
  SortAlongMortonCurve(mesh, out.visible);
  out.visibleChunkBounds = RunBounds(mesh, out.visible);
  out.visibleBounds = {INFINITY, -INFINITY, INFINITY, -INFINITY, INFINITY, -INFINITY};
  for (const std::array<float, 6>& run : out.visibleChunkBounds)
    for (int d = 0; d < 3; ++d) {
      out.visibleBounds[2 * d] = std::min(out.visibleBounds[2 * d], run[2 * d]);
      out.visibleBounds[2 * d + 1] = std::max(out.visibleBounds[2 * d + 1], run[2 * d + 1]);
    }
  return out;
}

}  // namespace pbvr
