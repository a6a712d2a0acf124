// Binned-SAH build (16 bins on the widest centroid axis, median split past depth 64) and a
// stack traversal collecting the items of every leaf whose box meets the ray.
#include "node/reference/CellBvh.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace pbvr {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr int kBins = 16;
constexpr int kMaxLeaf = 4;
constexpr int kMaxSahDepth = 64;
constexpr int kStackSize = 256;

struct Box {
  double lo[3] = {kInf, kInf, kInf}, hi[3] = {-kInf, -kInf, -kInf};
  void Grow(const Box& b) {
    for (int a = 0; a < 3; ++a) { lo[a] = std::min(lo[a], b.lo[a]); hi[a] = std::max(hi[a], b.hi[a]); }
  }
  double HalfArea() const {
    const double x = hi[0] - lo[0], y = hi[1] - lo[1], z = hi[2] - lo[2];
    return x < 0 ? 0 : x * y + y * z + z * x;
  }
};

float RoundDown(double x) {
  float f = static_cast<float>(x);
  return static_cast<double>(f) > x ? std::nextafter(f, -std::numeric_limits<float>::infinity()) : f;
}
float RoundUp(double x) {
  float f = static_cast<float>(x);
  return static_cast<double>(f) < x ? std::nextafter(f, std::numeric_limits<float>::infinity()) : f;
}

Box CellBox(const MeshPartition& mesh, int64_t cell) {
  Box b;
  for (int64_t k = mesh.offsets[cell]; k < mesh.offsets[cell + 1]; ++k)
    for (int a = 0; a < 3; ++a) {
      const double x = mesh.points[3 * int64_t(mesh.connectivity[k]) + a];
      b.lo[a] = std::min(b.lo[a], x);
      b.hi[a] = std::max(b.hi[a], x);
    }
  const double pad = 1e-7 * std::sqrt(std::pow(b.hi[0] - b.lo[0], 2) + std::pow(b.hi[1] - b.lo[1], 2) +
                                      std::pow(b.hi[2] - b.lo[2], 2)) + 1e-30;
  for (int a = 0; a < 3; ++a) {
    b.lo[a] = RoundDown(b.lo[a] - pad);
    b.hi[a] = RoundUp(b.hi[a] + pad);
  }
  return b;
}

}  // namespace

struct CellBvh::Build {
  std::vector<Box> boxes;
  std::vector<double> centroids;  // 3 per box
  std::vector<int32_t> order;
  std::vector<Node>& nodes;

  int32_t Recurse(int32_t begin, int32_t end, int depth) {
    const int32_t index = static_cast<int32_t>(nodes.size());
    nodes.push_back({});
    Box bounds, cb;
    for (int32_t i = begin; i < end; ++i) {
      bounds.Grow(boxes[order[i]]);
      const double* c = &centroids[3 * size_t(order[i])];
      for (int a = 0; a < 3; ++a) { cb.lo[a] = std::min(cb.lo[a], c[a]); cb.hi[a] = std::max(cb.hi[a], c[a]); }
    }
    Node& n = nodes[index];
    for (int a = 0; a < 3; ++a) { n.lo[a] = float(bounds.lo[a]); n.hi[a] = float(bounds.hi[a]); }  // already floats
    const int32_t mid = end - begin <= kMaxLeaf ? begin : Split(begin, end, cb, bounds, depth);
    if (mid == begin) {
      nodes[index].first = begin;
      nodes[index].count = end - begin;
      return index;
    }
    Recurse(begin, mid, depth + 1);
    const int32_t right = Recurse(mid, end, depth + 1);
    nodes[index].first = right;
    nodes[index].count = 0;
    return index;
  }

  // Partition point of [begin, end) (== begin: make a leaf).
  int32_t Split(int32_t begin, int32_t end, const Box& cb, const Box& bounds, int depth) {
    int axis = 0;
    for (int a = 1; a < 3; ++a)
      if (cb.hi[a] - cb.lo[a] > cb.hi[axis] - cb.lo[axis]) axis = a;
    const double lo = cb.lo[axis], extent = cb.hi[axis] - lo;
    if (!(extent > 0) || depth >= kMaxSahDepth) return MedianSplit(begin, end, axis);
    auto binOf = [&](int32_t item) {
      return std::min(kBins - 1, int((centroids[3 * size_t(item) + axis] - lo) / extent * kBins));
    };
    Box binBox[kBins];
    int64_t binCount[kBins] = {};
    for (int32_t i = begin; i < end; ++i) {
      const int b = binOf(order[i]);
      binBox[b].Grow(boxes[order[i]]);
      ++binCount[b];
    }
    double rightCost[kBins] = {};
    Box acc;
    int64_t cnt = 0;
    for (int b = kBins - 1; b > 0; --b) {
      acc.Grow(binBox[b]);
      cnt += binCount[b];
      rightCost[b] = acc.HalfArea() * double(cnt);
    }
    acc = Box();
    cnt = 0;
    double best = kInf;
    int bestBin = 0;
    for (int b = 1; b < kBins; ++b) {
      acc.Grow(binBox[b - 1]);
      cnt += binCount[b - 1];
      if (cnt == 0 || cnt == end - begin) continue;
      const double cost = acc.HalfArea() * double(cnt) + rightCost[b];
      if (cost < best) { best = cost; bestBin = b; }
    }
    if (bestBin == 0) return MedianSplit(begin, end, axis);
    if (end - begin <= 2 * kMaxLeaf && best >= bounds.HalfArea() * double(end - begin)) return begin;
    return int32_t(std::partition(order.begin() + begin, order.begin() + end,
                                  [&](int32_t item) { return binOf(item) < bestBin; }) - order.begin());
  }

  int32_t MedianSplit(int32_t begin, int32_t end, int axis) {
    const int32_t mid = begin + (end - begin) / 2;
    std::nth_element(order.begin() + begin, order.begin() + mid, order.begin() + end, [&](int32_t a, int32_t b) {
      return centroids[3 * size_t(a) + axis] < centroids[3 * size_t(b) + axis];
    });
    return mid;
  }
};

CellBvh::CellBvh(const MeshPartition& mesh, const std::vector<int64_t>& cells) {
  if (cells.empty()) return;
  Build b{{}, {}, {}, nodes_};
  b.boxes.reserve(cells.size());
  b.centroids.reserve(3 * cells.size());
  for (int64_t c : cells) {
    b.boxes.push_back(CellBox(mesh, c));
    for (int a = 0; a < 3; ++a) b.centroids.push_back(0.5 * (b.boxes.back().lo[a] + b.boxes.back().hi[a]));
  }
  b.order.resize(cells.size());
  for (size_t i = 0; i < cells.size(); ++i) b.order[i] = int32_t(i);
  nodes_.reserve(2 * cells.size() / kMaxLeaf + 1);
  b.Recurse(0, int32_t(cells.size()), 0);
  items_.resize(cells.size());
  for (size_t i = 0; i < cells.size(); ++i) items_[i] = cells[b.order[i]];
}

void CellBvh::Query(const std::array<double, 3>& o, const std::array<double, 3>& d, double tMin, double tMax,
                    std::vector<int64_t>& cells) const {
  if (nodes_.empty()) return;
  const double inv[3] = {1.0 / d[0], 1.0 / d[1], 1.0 / d[2]};
  auto hits = [&](const float* lo, const float* hi) {
    double t0 = tMin, t1 = tMax;
    for (int a = 0; a < 3; ++a) {
      if (d[a] == 0.0) {
        if (o[a] < lo[a] || o[a] > hi[a]) return false;
        continue;
      }
      double ta = (lo[a] - o[a]) * inv[a], tb = (hi[a] - o[a]) * inv[a];
      if (ta > tb) std::swap(ta, tb);
      t0 = std::max(t0, ta);
      t1 = std::min(t1, tb);
    }
    return t0 <= t1;
  };
  int32_t stack[kStackSize];
  int top = 0;
  stack[top++] = 0;
  while (top > 0) {
    const Node& n = nodes_[stack[--top]];
    if (!hits(n.lo, n.hi)) continue;
    if (n.count > 0) {
      cells.insert(cells.end(), items_.begin() + n.first, items_.begin() + n.first + n.count);
      continue;
    }
    const int32_t self = int32_t(&n - nodes_.data());
    stack[top++] = n.first;
    stack[top++] = self + 1;
  }
}

}  // namespace pbvr
