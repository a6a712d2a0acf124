#include "node/opacity/ProjectedOpacity.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <exception>
#include <thread>

#include "pbvr/Error.hpp"

namespace pbvr {
namespace {

using V3 = std::array<double, 3>;
V3 Sub(const V3& a, const V3& b) { return {a[0] - b[0], a[1] - b[1], a[2] - b[2]}; }
double Dot(const V3& a, const V3& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
V3 Cross(const V3& a, const V3& b) {
  return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}

// F(s) = integral of tau~ from the first breakpoint to s, constant-sloped beyond the ends as tau~ is
// clamped there. Exact at the breakpoints (tau~ is piecewise linear); between them read from a grid
// of kGrid cells by linear interpolation (its error, at most h^2 max|tau~'| / 8 with h the grid
// step, is far below the image's quantisation), so that a ray's integral costs no search.
class TauPrimitive {
 public:
  static constexpr int kGrid = 1 << 16;
  explicit TauPrimitive(const TransferTables& t) : s_(t.tauS.begin(), t.tauS.end()), v_(t.tauV.begin(), t.tauV.end()) {
    std::vector<double> knotF(s_.size(), 0.0);
    for (size_t i = 1; i < s_.size(); ++i) knotF[i] = knotF[i - 1] + 0.5 * (v_[i - 1] + v_[i]) * (s_[i] - s_[i - 1]);
    lo_ = s_.front(), hi_ = s_.back(), v0_ = v_.front(), vEnd_ = v_.back();
    const double span = s_.back() - s_.front();
    h_ = span > 0 ? span / kGrid : 0.0;  // one breakpoint: tau~ constant, F from the ends' terms alone
    invH_ = span > 0 ? 1.0 / h_ : 0.0;
    grid_.resize(kGrid + 1);
    size_t i = 0;
    for (int k = 0; k <= kGrid; ++k) {
      const double x = k == kGrid ? s_.back() : lo_ + k * h_;
      while (i + 1 < s_.size() - 1 && s_[i + 1] <= x) ++i;
      grid_[size_t(k)] = Exact(x, i, knotF);
    }
  }
  // The grid as RayLanes reads it (PrimitiveLanes, TauLanes).
  struct Table {
    const double* grid;
    double lo, hi, invH, v0, vEnd;
    bool sloped;  // h > 0
  };
  Table Lanes() const { return {grid_.data(), lo_, hi_, invH_, v0_, vEnd_, h_ > 0}; }

 private:
  double Exact(double x, size_t i, const std::vector<double>& knotF) const {
    if (s_.size() < 2) return v_.front() * (x - lo_);
    const double h = s_[i + 1] - s_[i], d = x - s_[i];
    const double slope = h > 0 ? (v_[i + 1] - v_[i]) / h : 0.0;
    return knotF[i] + d * (v_[i] + 0.5 * slope * d);
  }
  std::vector<double> s_, v_, grid_;
  double lo_ = 0, hi_ = 0, h_ = 1, invH_ = 1, v0_ = 0, vEnd_ = 0;
};

// One tetrahedron as its rays meet it: the four faces' outward planes n.x <= d and the field's
// gradient (s = s0 + g.(x - x0)).
struct Tet {
  V3 n[4];
  double d[4];
  V3 x0, g;
  double s0;
};

bool MakeTet(const V3 x[4], const double s[4], Tet& t) {
  static constexpr int kFace[4][3] = {{1, 2, 3}, {0, 3, 2}, {0, 1, 3}, {0, 2, 1}};
  for (int f = 0; f < 4; ++f) {
    const V3& a = x[kFace[f][0]];
    V3 n = Cross(Sub(x[kFace[f][1]], a), Sub(x[kFace[f][2]], a));
    double d = Dot(n, a);
    if (Dot(n, x[f]) > d) n = {-n[0], -n[1], -n[2]}, d = -d;  // outward: away from the opposite vertex
    t.n[f] = n;
    t.d[f] = d;
  }
  const V3 e1 = Sub(x[1], x[0]), e2 = Sub(x[2], x[0]), e3 = Sub(x[3], x[0]);
  const double det = Dot(e1, Cross(e2, e3));
  if (!(std::fabs(det) > 0)) return false;  // degenerate: no volume, no particles
  // g solves e_k . g = s_k - s_0: g = ((s1-s0) e2xe3 + (s2-s0) e3xe1 + (s3-s0) e1xe2) / det.
  const V3 c1 = Cross(e2, e3), c2 = Cross(e3, e1), c3 = Cross(e1, e2);
  for (int k = 0; k < 3; ++k) t.g[k] = ((s[1] - s[0]) * c1[k] + (s[2] - s[0]) * c2[k] + (s[3] - s[0]) * c3[k]) / det;
  t.x0 = x[0];
  t.s0 = s[0];
  return true;
}

}  // namespace

namespace {

// One tetrahedron as its rays see it. A ray is D = dir + a right + b up from the eye (perspective:
// the point at depth t is t D) or the line a right + b up + t dir (parallel); the face planes'
// n.D and the field's g.D are affine in a and b.
struct TetRays {
  double nDir[4], nUp[4], nRight[4], d[4];  // the faces' n.dir, n.up, n.right and planes n.x <= d
  double sEye, gDir, gUp, gRight;           // s at the eye, g.dir, g.up, g.right
  double tMin;                              // near-plane depth (perspective) or -inf
};

// Rays of one tet from any of its rows, evaluated together once kSize are queued (or the tet ends), so
// that the lanes stay full where the rows are short (small tets): each ray's (a, b) and the pixel
// it adds to.
struct RayBatch {
  static constexpr int kSize = 64;
  double a[kSize + 4] = {}, b[kSize + 4] = {}, lambda[kSize + 4] = {};  // rounded up to the lanes
  uint32_t pixel[kSize] = {};
  int n = 0;
};

// A batch's rays four at a time, in vectors of selects: the segment (ta, tb) in the tet, s at both ends
// and the integral of tau~ over it. Every lane does the IEEE operations one ray at a time would, in
// the same order (std::clamp, std::min and std::max written out as they compare), so the bits do
// not depend on the vector width; only the table's loads are one lane at a time.
// (-Wpsabi: 32-byte vectors pass differently with AVX; these never cross a call.)
#pragma GCC diagnostic ignored "-Wpsabi"
using V4 = double __attribute__((vector_size(32)));
using M4 = long long __attribute__((vector_size(32)));  // a comparison's lanes: all ones or zero
using I4 = int __attribute__((vector_size(16)));

#define PBVR_LANES_INLINE inline __attribute__((always_inline))
PBVR_LANES_INLINE V4 Splat(double x) { return V4{x, x, x, x}; }
PBVR_LANES_INLINE V4 Select(M4 m, V4 yes, V4 no) { return m ? yes : no; }  // per lane
// std::clamp(x, lo, hi) for lo < hi: x < lo ? lo : (hi < x ? hi : x).
PBVR_LANES_INLINE V4 Clamp(V4 x, V4 lo, V4 hi) { return Select(x < lo, lo, Select(hi < x, hi, x)); }

// F(s): the grid cell's chord, plus tau~'s constant ends beyond the table.
PBVR_LANES_INLINE V4 PrimitiveLanes(const TauPrimitive::Table& t, V4 s) {
  const V4 zero = Splat(0.0);
  const V4 u = Clamp((s - Splat(t.lo)) * Splat(t.invH), zero, Splat(TauPrimitive::kGrid - 1e-6));
  const I4 k = __builtin_convertvector(u, I4);
  const V4 w = u - __builtin_convertvector(k, V4);
  V4 f0, f1;
  for (int l = 0; l < 4; ++l) f0[l] = t.grid[size_t(k[l])], f1[l] = t.grid[size_t(k[l]) + 1];
  const V4 below = s - Splat(t.lo), above = s - Splat(t.hi);
  return f0 + w * (f1 - f0) + Splat(t.v0) * Select(zero < below, zero, below) +  // std::min(s - lo, 0)
         Splat(t.vEnd) * Select(above < zero, zero, above);                     // std::max(s - hi, 0)
}

// tau~ near s: the mean over its grid cell (within h max|tau~'| / 2 of tau~(s)).
PBVR_LANES_INLINE V4 TauLanes(const TauPrimitive::Table& t, V4 s) {
  if (!t.sloped) return Splat(t.v0);
  const I4 k = __builtin_convertvector(
      Clamp((s - Splat(t.lo)) * Splat(t.invH), Splat(0.0), Splat(TauPrimitive::kGrid - 1e-6)), I4);
  V4 f0, f1;
  for (int l = 0; l < 4; ++l) f0[l] = t.grid[size_t(k[l])], f1[l] = t.grid[size_t(k[l]) + 1];
  return (f1 - f0) * Splat(t.invH);
}

template <bool kPerspective>
PBVR_LANES_INLINE void RayLanes(const TetRays& tet, const TauPrimitive::Table& table, const double* aIn,
                                const double* bIn, int n, double* __restrict lambda) {
  const TetRays r = tet;  // in registers: the stores cannot alias it
  const TauPrimitive::Table t = table;
  const V4 zero = Splat(0.0), inf = Splat(INFINITY), minusInf = Splat(-INFINITY);
  for (int k = 0; k < n; k += 4) {
    V4 a, b;
    __builtin_memcpy(&a, aIn + k, sizeof a);
    __builtin_memcpy(&b, bIn + k, sizeof b);
    V4 ta = Splat(r.tMin), tb = inf;
    for (int f = 0; f < 4; ++f) {  // eye-relative x = t D: t n.D <= d / x = a right + b up + t dir
      const V4 den = kPerspective ? (Splat(r.nDir[f]) + b * Splat(r.nUp[f])) + a * Splat(r.nRight[f]) : Splat(r.nDir[f]);
      const V4 num = kPerspective ? Splat(r.d[f]) : (Splat(r.d[f]) - b * Splat(r.nUp[f])) - a * Splat(r.nRight[f]);
      const V4 q = num / den;
      ta = Select(den < zero, Select(ta < q, q, ta), ta);              // std::max(ta, q)
      tb = Select(den > zero, Select(q < tb, q, tb), tb);              // std::min(tb, q)
      tb = Select(den == zero, Select(num < zero, minusInf, tb), tb);  // parallel to the face, outside it
    }
    // Inside over [ta, tb] (finite where hit, so that the lookups stay in the table).
    const V4 span = tb - ta;
    const V4 inside = Select(span > zero, Select(span < inf, span, zero), zero);
    ta = Select(inside > zero, ta, zero), tb = Select(inside > zero, tb, zero);
    V4 len = Splat(1.0);  // |D|
    if (kPerspective) {
      len = Splat(1.0) + a * a + b * b;
      for (int l = 0; l < 4; ++l) len[l] = std::sqrt(len[l]);
    }
    // s at depth t: sBase + t sd.
    const V4 sd = kPerspective ? (Splat(r.gDir) + b * Splat(r.gUp)) + a * Splat(r.gRight) : Splat(r.gDir);
    const V4 sBase = kPerspective ? Splat(r.sEye) + a * zero : (Splat(r.sEye) + b * Splat(r.gUp)) + a * Splat(r.gRight);
    const V4 sA = sBase + sd * ta, sB = sBase + sd * tb;
    // The segment's mean tau~: the chord of F, or tau~ at the middle where s barely changes along it.
    const V4 ds = sB - sA;
    const M4 sloped = (ds < zero ? -ds : ds) > Splat(1e-9);  // std::fabs(ds) > 1e-9
    V4 mean = (PrimitiveLanes(t, sB) - PrimitiveLanes(t, sA)) / Select(sloped, ds, Splat(1.0));
    const long long allSloped = sloped[0] & sloped[1] & sloped[2] & sloped[3];
    if (!allSloped) mean = Select(sloped, mean, TauLanes(t, Splat(0.5) * (sA + sB)));  // only where a lane is flat
    const V4 depth = mean * (inside * len);
    __builtin_memcpy(lambda + k, &depth, sizeof depth);
  }
}

// The cell loop (AddCells, everything it calls inlined) is built twice on x86-64, for AVX2 and for
// the baseline, and chosen at load time. Not with FMA: contracted products would change the bits.
#if defined(__x86_64__) && defined(__GNUC__)
#define PBVR_LANE_CLONES __attribute__((target_clones("avx2", "default"), flatten))
#else
#define PBVR_LANE_CLONES
#endif


// Each ray passes this far (in sub-pixels) right of and below its sub-pixel's centre. A ray that
// lies in a face shared by two tets, as the centres on an image's diagonal or middle row do for a
// mesh split along planes through the eye, would be inside both or neither of them, as their face
// planes round; just off the face it is inside exactly one. Any point of the sub-pixel samples its
// box filter alike.
constexpr double kJitterX = 0x1p-20, kJitterY = 0x1.6a09e6p-21;

// The rays' image-plane coordinates and pixels by sub-pixel row j and column i, once per frame
// instead of per tet and row: b and the row's first pixel, a and the column's pixel offset.
struct RayGrid {
  std::vector<double> b, a;
  std::vector<uint32_t> rowPixel, colPixel;
  RayGrid(const device::ViewParams& vp, int R) {
    const int W = vp.width, H = vp.height;
    const double scale = vp.pixelScale;
    for (int j = 0; j < H * R; ++j) {
      const double yc = j + 0.5 + kJitterY;
      b.push_back((vp.halfH - (R == 1 ? yc : yc / R)) / scale);  // yc / 1 is yc: no division
      rowPixel.push_back(uint32_t(j / R) * uint32_t(W));
    }
    for (int i = 0; i < W * R; ++i) {
      const double ac = i + 0.5 + kJitterX;
      a.push_back(((R == 1 ? ac : ac / R) - vp.halfW) / scale);
      colPixel.push_back(uint32_t(i / R));
    }
  }
};

// What every tet of a frame shares.
struct View {
  const device::ViewParams& vp;
  V3 eye, dir, right, up;
  int W, H, R;
  double scale, weight;
  bool perspective;
  double da;  // a's step from one ray to the next, 1 / (R scale)
  const RayGrid& grid;
};

// The hull of 4 points (sub-pixel units) as its rows cross it: the 6 point pairs in two vectors of
// lanes (the last two lanes repeat the first pair, which changes no extreme).
struct HullPairs {
  V4 xp[2], xq[2], dx[2], ya[2], dy[2], lo[2], hi[2];
  M4 flat[2];
  void Set(const double* px, const double* py) {
    static constexpr int kP[8] = {0, 0, 0, 1, 1, 2, 0, 0}, kQ[8] = {1, 2, 3, 2, 3, 3, 1, 1};
    const auto lanes = [&](int h, auto f) {
      const int* p = kP + 4 * h;
      const int* q = kQ + 4 * h;
      return V4{f(p[0], q[0]), f(p[1], q[1]), f(p[2], q[2]), f(p[3], q[3])};
    };
    for (int h = 0; h < 2; ++h) {
      xp[h] = lanes(h, [&](int p, int) { return px[p]; });
      xq[h] = lanes(h, [&](int, int q) { return px[q]; });
      dx[h] = lanes(h, [&](int p, int q) { return px[q] - px[p]; });
      ya[h] = lanes(h, [&](int p, int) { return py[p]; });
      dy[h] = lanes(h, [&](int p, int q) { return py[q] - py[p]; });
      lo[h] = lanes(h, [&](int p, int q) { return std::min(py[p], py[q]); });
      hi[h] = lanes(h, [&](int p, int q) { return std::max(py[p], py[q]); });
      flat[h] = ya[h] == lanes(h, [&](int, int q) { return py[q]; });
    }
  }
  // The row yc's span [xl, xr]: as the pairs' loop in AddTet, lane by lane, then over the lanes.
  PBVR_LANES_INLINE void Span(double yc, double& xl, double& xr) const {
    const V4 y = Splat(yc), inf = Splat(INFINITY), minusInf = Splat(-INFINITY);
    V4 l = inf, r = minusInf;
    for (int h = 0; h < 2; ++h) {
      const M4 in = ~((y < lo[h]) | (y > hi[h]));
      const V4 xc = Select(flat[h], xp[h], xp[h] + dx[h] * (y - ya[h]) / dy[h]);
      const V4 x2 = Select(flat[h], xq[h], xc);
      const V4 mn = Select(x2 < xc, x2, xc), mx = Select(xc < x2, x2, xc);
      l = Select(in & (mn < l), mn, l), r = Select(in & (r < mx), mx, r);
    }
    xl = std::min({l[0], l[1], l[2], l[3]}), xr = std::max({r[0], r[1], r[2], r[3]});
  }
};

// A cell's node as its tets see it: position (eye-relative), field value, depth along the view
// direction and, where in front of the near plane (or with a parallel projection), its place on the
// image in sub-pixel units (centre k at k + 0.5). Found once per node, not once per tet.
struct Node {
  V3 x;
  double s, z, px, py;
};

// The image point of X at view depth `depth`.
void ImagePoint(const View& v, const V3& X, double depth, double& px, double& py) {
  const double inv = v.perspective ? 1.0 / depth : 1.0;
  px = (v.vp.halfW + Dot(X, v.right) * v.scale * inv) * v.R;
  py = (v.vp.halfH - Dot(X, v.up) * v.scale * inv) * v.R;
}

Node MakeNode(const View& v, const V3& x, double s) {
  Node n{x, s, Dot(x, v.dir), 0, 0};
  if (!v.perspective || n.z >= v.vp.nearZ) ImagePoint(v, x, n.z, n.px, n.py);
  return n;
}

// One tetrahedron (its nodes) into `out`.
void AddTet(const View& v, const TauPrimitive::Table& table, const Node* const node[4], RayBatch& batch,
            std::vector<uint64_t>& out, OpticalDepthStats& st) {
  const int W = v.W, H = v.H, R = v.R;
  const V3 x[4] = {node[0]->x, node[1]->x, node[2]->x, node[3]->x};
  const double s[4] = {node[0]->s, node[1]->s, node[2]->s, node[3]->s};
  const double z[4] = {node[0]->z, node[1]->z, node[2]->z, node[3]->z};
  // The part in front of the near plane (perspective) projects into the hull of its nodes there and
  // of the plane's crossings of its edges: those points on the image.
  double px[10], py[10];
  int m = 0;
  auto add = [&](const V3& X, double depth) {
    ImagePoint(v, X, depth, px[m], py[m]);
    ++m;
  };
  for (int p = 0; p < 4; ++p)
    if (!v.perspective || z[p] >= v.vp.nearZ) px[m] = node[p]->px, py[m] = node[p]->py, ++m;
  if (m == 0) return;
  if (v.perspective && m < 4)
    for (int p = 0; p < 4; ++p)
      for (int q = p + 1; q < 4; ++q)
        if ((z[p] >= v.vp.nearZ) != (z[q] >= v.vp.nearZ)) {
          const double f = (v.vp.nearZ - z[p]) / (z[q] - z[p]);
          add({x[p][0] + f * (x[q][0] - x[p][0]), x[p][1] + f * (x[q][1] - x[p][1]), x[p][2] + f * (x[q][2] - x[p][2])},
              v.vp.nearZ);
        }
  const double y0 = *std::min_element(py, py + m), y1 = *std::max_element(py, py + m);
  const int j0 = std::max(0, int(std::ceil(y0 - 0.5 - kJitterY)));
  const int j1 = std::min(H * R - 1, int(std::floor(y1 - 0.5 - kJitterY)));
  if (j0 > j1) return;
  Tet t;
  if (!MakeTet(x, s, t)) return;
  ++st.cells;
  TetRays tr;
  tr.sEye = t.s0 - Dot(t.g, t.x0);  // s at the eye (the origin of the eye-relative frame)
  tr.gDir = Dot(t.g, v.dir), tr.gRight = Dot(t.g, v.right), tr.gUp = Dot(t.g, v.up);
  for (int f = 0; f < 4; ++f)
    tr.nDir[f] = Dot(t.n[f], v.dir), tr.nRight[f] = Dot(t.n[f], v.right), tr.nUp[f] = Dot(t.n[f], v.up), tr.d[f] = t.d[f];
  tr.tMin = v.perspective ? v.vp.nearZ : -INFINITY;  // perspective: t along D is the view depth
  const auto flush = [&] {
    if (v.perspective) RayLanes<true>(tr, table, batch.a, batch.b, batch.n, batch.lambda);
    else RayLanes<false>(tr, table, batch.a, batch.b, batch.n, batch.lambda);
    for (int k = 0; k < batch.n; ++k)
      if (batch.lambda[k] > 0) out[batch.pixel[k]] += uint64_t(batch.lambda[k] * v.weight + 0.5);
    batch.n = 0;
  };
  // The rows' rays, each row's span [xl, xr] of the points' hull by span(yc, xl, xr).
  const auto rows = [&](const auto& span) {
    for (int j = j0; j <= j1; ++j) {
      double xl = INFINITY, xr = -INFINITY;
      span(j + 0.5 + kJitterY, xl, xr);
      const int i0 = std::max(0, int(std::ceil(xl - 0.5 - kJitterX)));
      const int i1 = std::min(W * R - 1, int(std::floor(xr - 0.5 - kJitterX)));
      if (i0 > i1) continue;
      const double b = v.grid.b[size_t(j)], a0 = v.grid.a[size_t(i0)];
      const uint32_t rowPixel = v.grid.rowPixel[size_t(j)];
      const uint32_t* colPixel = v.grid.colPixel.data() + i0;
      const int n = i1 - i0 + 1;
      for (int k = 0; k < n; ++k) {
        if (batch.n == RayBatch::kSize) flush();
        batch.a[batch.n] = a0 + k * v.da, batch.b[batch.n] = b;
        batch.pixel[batch.n++] = rowPixel + colPixel[k];
      }
      st.rays += n;
    }
  };
  if (m == 4) {  // the hull's point pairs in lanes (not zero-initialised: that cost more than a small tet's rays)
    HullPairs pairs;
    pairs.Set(px, py);
    rows([&](double yc, double& xl, double& xr) { pairs.Span(yc, xl, xr); });
  } else {  // a near-plane cut: the extremes of the point pairs' crossings of the row, one at a time
    rows([&](double yc, double& xl, double& xr) {
      for (int p = 0; p < m; ++p)
        for (int q = p + 1; q < m; ++q) {
          const double ya = py[p], yb = py[q];
          if ((yc < std::min(ya, yb)) || (yc > std::max(ya, yb))) continue;
          const double xc = ya == yb ? px[p] : px[p] + (px[q] - px[p]) * (yc - ya) / (yb - ya);
          const double xq = ya == yb ? px[q] : xc;
          xl = std::min({xl, xc, xq}), xr = std::max({xr, xc, xq});
        }
    });
  }
  if (batch.n > 0) flush();
}

// Hexahedra (VTK order, pyramids stored collapsed) in 6 tets about the diagonal 0-6, wedges in 3:
// each with the linear interpolant of the cell's nodes (the cell's own field is trilinear, and a
// hexahedron's faces may be curved: docs/scene.md, Opacity from rays, says what that costs).
constexpr int kHexTets[6][4] = {{0, 1, 2, 6}, {0, 2, 3, 6}, {0, 3, 7, 6}, {0, 7, 4, 6}, {0, 4, 5, 6}, {0, 5, 1, 6}};
constexpr int kWedgeTets[3][4] = {{0, 1, 2, 3}, {1, 2, 3, 4}, {2, 3, 4, 5}};

void AddSplit(const View& v, const TauPrimitive::Table& table, const Node* const* nodes, const int (*split)[4], int parts,
              RayBatch& batch, std::vector<uint64_t>& out, OpticalDepthStats& st) {
  for (int k = 0; k < parts; ++k) {
    const Node* const tet[4] = {nodes[split[k][0]], nodes[split[k][1]], nodes[split[k][2]], nodes[split[k][3]]};
    AddTet(v, table, tet, batch, out, st);
  }
}

// The reference cube's corners in VTK hexahedron order, and the trilinear map and field there.
constexpr double kCube[8][3] = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}, {0, 0, 1}, {1, 0, 1}, {1, 1, 1}, {0, 1, 1}};
void Trilinear(const V3* x, const double* s, double u, double v, double w, V3& X, double& S) {
  X = {0, 0, 0}, S = 0;
  for (int p = 0; p < 8; ++p) {
    const double n = (kCube[p][0] ? u : 1 - u) * (kCube[p][1] ? v : 1 - v) * (kCube[p][2] ? w : 1 - w);
    for (int k = 0; k < 3; ++k) X[k] += n * x[p][k];
    S += n * s[p];
  }
}

// The trilinear terms (uv, vw, uw, uvw) of f at the 8 nodes, summed in magnitude: 0 for an affine f.
double TrilinearPart(const double f[8]) {
  return std::fabs(f[0] - f[1] + f[2] - f[3]) + std::fabs(f[0] - f[3] + f[7] - f[4]) +
         std::fabs(f[0] - f[1] + f[5] - f[4]) + std::fabs(f[6] - f[2] - f[5] - f[7] + f[1] + f[3] + f[4] - f[0]);
}

// A hexahedron whose map and field the 6 tets' linear interpolant follows closely: its trilinear
// terms below kAffineTolerance of the field's frame (the transfer function's range is [0, 1]) and of
// its size. Others are split into octants (Trilinear), which quarters the interpolant's error
// (docs/performance.md, Opacity from rays: the tolerance against the image's error).
constexpr double kAffineTolerance = 1e-2;
bool NearlyAffine(const V3* x, const double* s) {
  if (TrilinearPart(s) > kAffineTolerance) return false;
  double size = 0, twist = 0;
  for (int k = 0; k < 3; ++k) {
    const double f[8] = {x[0][k], x[1][k], x[2][k], x[3][k], x[4][k], x[5][k], x[6][k], x[7][k]};
    twist += TrilinearPart(f);
    size += std::fabs(x[1][k] - x[0][k]) + std::fabs(x[3][k] - x[0][k]) + std::fabs(x[4][k] - x[0][k]);
  }
  return twist <= kAffineTolerance * size;
}

// The cells [first, last) of `cells` into `out` (OpticalDepthImage sized already); their counts added
// to `total` at the end (counted on this thread's stack: the threads' totals share cache lines).
PBVR_LANE_CLONES void AddCells(const MeshPartition& mesh, const TauPrimitive& F, const device::ViewParams& vp, int R,
                               const RayGrid& grid, const uint32_t* cells, size_t count, std::vector<uint64_t>& out,
                               OpticalDepthStats& total) {
  OpticalDepthStats st;
  const View v{vp,
               {vp.eye[0], vp.eye[1], vp.eye[2]},
               {vp.dir[0], vp.dir[1], vp.dir[2]},
               {vp.right[0], vp.right[1], vp.right[2]},
               {vp.up[0], vp.up[1], vp.up[2]},
               vp.width,
               vp.height,
               R,
               vp.pixelScale,
               std::ldexp(1.0 / (R * R), OpticalDepthImage::kFixedBits),
               vp.perspective != 0,
               1.0 / (R * vp.pixelScale),
               grid};
  const float* scalars = mesh.Scalars();
  const TauPrimitive::Table table = F.Lanes();
  RayBatch batch;
  for (size_t e = 0; e < count; ++e) {
    const size_t c = cells[e];
    const uint8_t kind = mesh.kinds[c];
    const int nodes = NodesOf(kind);
    const int64_t o = mesh.offsets[c];
    V3 x[8];
    double s[8];
    bool nan = false;
    for (int p = 0; p < nodes; ++p) {
      const size_t node = size_t(mesh.connectivity[size_t(o + p)]);
      for (int k = 0; k < 3; ++k) x[p][k] = double(mesh.points[3 * node + k]) - v.eye[k];  // eye-relative
      s[p] = mesh.cellScalars ? scalars[c] : scalars[node];
      nan = nan || std::isnan(s[p]);
    }
    if (nan) continue;  // its particles are dropped
    Node node[8];
    const Node* const corner[8] = {node, node + 1, node + 2, node + 3, node + 4, node + 5, node + 6, node + 7};
    if (kind == kHexahedron && !NearlyAffine(x, s)) {  // its 8 octants, each in 6 tets
      // The octants' 27 corners: the trilinear map and field at u, v, w in {0, 1/2, 1}.
      Node lattice[27];
      for (int c = 0; c < 27; ++c) {
        V3 X;
        double S;
        Trilinear(x, s, 0.5 * (c % 3), 0.5 * (c / 3 % 3), 0.5 * (c / 9), X, S);
        lattice[c] = MakeNode(v, X, S);
      }
      for (int oct = 0; oct < 8; ++oct) {
        const Node* octant[8];
        for (int p = 0; p < 8; ++p)
          octant[p] = &lattice[((oct & 1) + int(kCube[p][0])) + 3 * ((oct >> 1 & 1) + int(kCube[p][1])) +
                               9 * ((oct >> 2) + int(kCube[p][2]))];
        AddSplit(v, table, octant, kHexTets, 6, batch, out, st);
      }
      ++st.hexesRefined;
      continue;
    }
    for (int p = 0; p < nodes; ++p) node[p] = MakeNode(v, x[p], s[p]);
    if (kind == kTetra) AddTet(v, table, corner, batch, out, st);
    else if (kind == kHexahedron) AddSplit(v, table, corner, kHexTets, 6, batch, out, st);
    else AddSplit(v, table, corner, kWedgeTets, 3, batch, out, st);
  }
  total.cells += st.cells, total.rays += st.rays, total.hexesRefined += st.hexesRefined;
}

}  // namespace

int OpacityTetsOf(const MeshPartition& mesh, size_t c) {
  const uint8_t kind = mesh.kinds[c];
  if (kind != kHexahedron) return kind == kTetra ? 1 : 3;
  V3 x[8];  // NearlyAffine's terms do not depend on the frame's origin
  double s[8];
  for (int p = 0; p < 8; ++p) {
    const size_t node = size_t(mesh.connectivity[size_t(mesh.offsets[c] + p)]);
    for (int k = 0; k < 3; ++k) x[p][k] = double(mesh.points[3 * node + k]);
    s[p] = mesh.cellScalars ? mesh.Scalars()[c] : mesh.Scalars()[node];
  }
  return NearlyAffine(x, s) ? 6 : 48;
}

void AddOpticalDepth(const MeshPartition& mesh, const TransferFunction& tf, const device::ViewParams& view,
                     int raysPerSide, const std::vector<uint32_t>& cells, int threads, OpticalDepthImage& out,
                     OpticalDepthStats* stats) {
  const int W = view.width, H = view.height, R = raysPerSide;
  if (R < 1) throw UsageError("projected opacity: rays per pixel side must be >= 1");
  if (out.sum.empty()) out = {W, H, std::vector<uint64_t>(size_t(W) * H, 0)};
  const TauPrimitive F(tf.Tables());
  const RayGrid grid(view, R);
  // Runs of kRun consecutive (Morton-ordered) cells, taken by the threads as they finish the last
  // (a run's cost varies with its cells' size on the image), each thread into its own sums, added at
  // the end: integers, so any split gives the same bytes.
  constexpr size_t kRun = 2048;
  threads = int(std::clamp<size_t>(size_t(std::max(threads, 1)), 1, std::max<size_t>(1, cells.size() / (2 * kRun))));
  std::vector<std::vector<uint64_t>> sums(size_t(threads - 1), std::vector<uint64_t>(out.sum.size(), 0));
  std::vector<OpticalDepthStats> st(static_cast<size_t>(threads));
  std::vector<std::exception_ptr> failure(static_cast<size_t>(threads));
  std::atomic<size_t> next{0};
  auto work = [&](int k) {
    try {
      for (size_t first; (first = next.fetch_add(kRun)) < cells.size();)
        AddCells(mesh, F, view, R, grid, cells.data() + first, std::min(kRun, cells.size() - first),
                 k == 0 ? out.sum : sums[size_t(k - 1)], st[size_t(k)]);
    } catch (...) {
      failure[size_t(k)] = std::current_exception();
      next = cells.size();  // the others stop at their run's end
    }
  };
  std::vector<std::thread> pool;
  for (int k = 1; k < threads; ++k) pool.emplace_back(work, k);
  work(0);
  for (std::thread& t : pool) t.join();
  for (const std::exception_ptr& f : failure)
    if (f) std::rethrow_exception(f);
  for (const std::vector<uint64_t>& part : sums)
    for (size_t i = 0; i < part.size(); ++i) out.sum[i] += part[i];
  if (stats) {
    *stats = {};
    for (const OpticalDepthStats& s : st) stats->cells += s.cells, stats->rays += s.rays, stats->hexesRefined += s.hexesRefined;
  }
}

}  // namespace pbvr
