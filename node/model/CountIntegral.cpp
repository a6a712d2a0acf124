// The integral of tau~(s(x)) over a cell (the camera-independent part of eq. 8).
// Tetrahedra: exact, from the quadratic B-spline density of a linear field.
// Hexahedra (and wedges, as hexes with a collapsed edge): 2x2x2 Gauss, exact when no breakpoint of
// tau~ lies inside the cell's field range. Otherwise the field is linear and det J quadratic along
// every line of one reference axis u, so each line integral is exact (split at the breakpoints);
// across the lines Gauss rules run on pieces cut where the "seams" (steps, strong kinks, and where
// tau~ is far from cubic) meet the line-end faces, on which the line integral is smooth.
#include "node/model/CountIntegral.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include "node/device/DeviceMath.h"

namespace pbvr {
namespace {

// ---- tau~ in double ------------------------------------------------------------------------

// tau~ over the float tables, evaluated in double: the kernels' breakpoints and values, clamped.
class TauCurve {
 public:
  explicit TauCurve(const TransferTables& t)
      : xs_(t.tauS.data()), ys_(t.tauV.data()), n_(static_cast<int>(t.tauS.size())) {}
  int Size() const { return n_; }
  double X(int i) const { return xs_[i]; }
  double Y(int i) const { return ys_[i]; }
  // The linear piece j holding t: -1 below xs[0], n-1 from xs[n-1] on, else xs[j] <= t < xs[j+1].
  int Piece(double t) const {
    return static_cast<int>(std::upper_bound(xs_, xs_ + n_, t, [](double a, float x) { return a < x; }) - xs_) - 1;
  }
  // Piece j at t (its linear extension).
  double Eval(int j, double t) const { return j < 0 ? ys_[0] : j >= n_ - 1 ? ys_[n_ - 1] : ys_[j] + Slope(j) * (t - xs_[j]); }
  double operator()(double t) const { return Eval(Piece(t), t); }
  double LeftLimit(double t) const { return Eval(Piece(std::nextafter(t, -INFINITY)), t); }
  // Slope of piece j (0 outside the table and on the zero-width pieces of steps).
  double Slope(int j) const {
    if (j < 0 || j >= n_ - 1 || !(xs_[j + 1] > xs_[j])) return 0.0;
    return (static_cast<double>(ys_[j + 1]) - ys_[j]) / (static_cast<double>(xs_[j + 1]) - xs_[j]);
  }
  // Breakpoints strictly inside (lo, hi): [First(lo), End(hi)).
  int First(double lo) const { return Piece(lo) + 1; }
  int End(double hi) const { return Piece(std::nextafter(hi, -INFINITY)) + 1; }

 private:
  const float* xs_;
  const float* ys_;
  int n_;
};

// Clamps NaN and huge field values so that every product below stays finite.
double Sane(double s) { return std::isnan(s) ? 0.0 : std::clamp(s, -1e100, 1e100); }

// ---- tetrahedra ----------------------------------------------------------------------------

// One quadratic piece of the density on [a, b], given by its values at a, (a+b)/2 and b.
struct DensityPiece {
  double a, b, pa, pm, pb;
  double At(double t) const {  // quadratic Lagrange interpolation
    double u = (t - a) / (b - a);
    return pa * 2.0 * (u - 0.5) * (u - 1.0) - pm * 4.0 * u * (u - 1.0) + pb * 2.0 * u * (u - 0.5);
  }
};

// integral of tau~ p over the piece: split at the breakpoints inside, Simpson on each sub-interval
// (tau~ linear times p quadratic is cubic: exact).
double IntegratePiece(const TauCurve& tau, const DensityPiece& d) {
  double sum = 0.0, c = d.a;
  for (int j = tau.Piece(d.a);; ++j) {
    double next = j + 1 < tau.Size() ? tau.X(j + 1) : INFINITY;
    double e = std::min(next, d.b);
    if (e > c) {
      double m = 0.5 * (c + e);
      double pc = c == d.a ? d.pa : d.At(c), pe = e == d.b ? d.pb : d.At(e);
      sum += (e - c) / 6.0 * (tau.Eval(j, c) * pc + 4.0 * tau.Eval(j, m) * d.At(m) + tau.Eval(j, e) * pe);
    }
    if (next >= d.b) break;
    c = std::max(c, next);
  }
  return sum;
}

// ---- hexahedra: the cell -------------------------------------------------------------------

constexpr double kG2 = 0.21132486540518711775;  // 2-point Gauss-Legendre on [0, 1]: 1/2 -+ 1/(2 sqrt 3)

// VTK hex node i sits at reference corner kCorner[i].
constexpr int kCorner[8][3] = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}, {0, 0, 1}, {1, 0, 1}, {1, 1, 1}, {0, 1, 1}};

// A hexahedron, or a wedge as the hex (0,1,2,2,3,4,5,5): its trilinear map is the wedge map after the
// Duffy map (r, s) -> (r (1 - s), s), whose Jacobian 1 - s makes the two integrals equal.
struct Hex {
  float v[24];        // nodes relative to node 0 (det J is translation invariant)
  double f[2][2][2];  // field at the corners [r][s][t]
  double lo, hi;      // field range
};

Hex MakeHex(uint8_t kind, const float* v, const float* sv, double cellValue) {
  static constexpr int kWedgeAsHex[8] = {0, 1, 2, 2, 3, 4, 5, 5};
  Hex h;
  h.lo = INFINITY;
  h.hi = -INFINITY;
  for (int i = 0; i < 8; ++i) {
    int src = kind == PBVR_KIND_WEDGE ? kWedgeAsHex[i] : i;
    for (int k = 0; k < 3; ++k) h.v[3 * i + k] = v[3 * src + k] - v[k];
    double s = Sane(sv ? sv[src] : cellValue);
    h.f[kCorner[i][0]][kCorner[i][1]][kCorner[i][2]] = s;
    h.lo = std::min(h.lo, s);
    h.hi = std::max(h.hi, s);
  }
  return h;
}

double Trilinear(const double f[2][2][2], double r, double s, double t) {
  double a = (1 - s) * ((1 - t) * f[0][0][0] + t * f[0][0][1]) + s * ((1 - t) * f[0][1][0] + t * f[0][1][1]);
  double b = (1 - s) * ((1 - t) * f[1][0][0] + t * f[1][0][1]) + s * ((1 - t) * f[1][1][0] + t * f[1][1][1]);
  return (1 - r) * a + r * b;
}

// Signed det J at reference (r, s, t), from the kernels' shape functions.
double DetJ(const Hex& h, float r, float s, float t) {
  float N[8], dN[24], j0[3] = {0, 0, 0}, j1[3] = {0, 0, 0}, j2[3] = {0, 0, 0};
  device::HexShape(r, s, t, N, dN);
  for (int n = 0; n < 8; ++n)
    for (int a = 0; a < 3; ++a) {
      j0[a] += dN[3 * n] * h.v[3 * n + a];
      j1[a] += dN[3 * n + 1] * h.v[3 * n + a];
      j2[a] += dN[3 * n + 2] * h.v[3 * n + a];
    }
  return device::Det3(j0, j1, j2);
}

// Signed det J at the 27 nodes {0, 1/2, 1}^3 [r][s][t]: the trilinear map's derivative along one
// axis is bilinear in the other two, so the 3 x 9 columns are blends of the 4 edges along each axis.
void NodalDetJ(const Hex& h, double out[3][3][3]) {
  static constexpr int kEdge[3][4][2] = {{{0, 1}, {3, 2}, {4, 5}, {7, 6}},   // along r: (s, t) = 00 10 01 11
                                         {{0, 3}, {1, 2}, {4, 7}, {5, 6}},   // along s: (r, t)
                                         {{0, 4}, {1, 5}, {3, 7}, {2, 6}}};  // along t: (r, s)
  float col[3][3][3][3];  // [axis][a][b][k]: derivative along axis at the other two coordinates a/2, b/2
  for (int axis = 0; axis < 3; ++axis) {
    float e[4][3];
    for (int m = 0; m < 4; ++m)
      for (int k = 0; k < 3; ++k) e[m][k] = h.v[3 * kEdge[axis][m][1] + k] - h.v[3 * kEdge[axis][m][0] + k];
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < 3; ++b)
        for (int k = 0; k < 3; ++k) {
          float x = 0.5f * a, y = 0.5f * b;
          col[axis][a][b][k] = (1 - x) * (1 - y) * e[0][k] + x * (1 - y) * e[1][k] + (1 - x) * y * e[2][k] + x * y * e[3][k];
        }
  }
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      for (int k = 0; k < 3; ++k) out[i][j][k] = device::Det3(col[0][j][k], col[1][i][k], col[2][i][j]);
}

// 2x2x2 Gauss: tau~ is one linear piece over the field range and det J is triquadratic, so the
// integrand has degree <= 3 per axis (exact unless det J changes sign in a tangled cell).
double GaussHex(const TauCurve& tau, const Hex& h) {
  int piece = tau.Piece(0.5 * (h.lo + h.hi));
  double sum = 0.0;
  for (int q = 0; q < 8; ++q) {
    double r = q & 1 ? 1 - kG2 : kG2, s = q & 2 ? 1 - kG2 : kG2, t = q & 4 ? 1 - kG2 : kG2;
    sum += tau.Eval(piece, Trilinear(h.f, r, s, t)) * std::fabs(DetJ(h, r, s, t));
  }
  return sum / 8.0;
}

// ---- hexahedra: seams ----------------------------------------------------------------------

// A breakpoint inside the field range is a seam if it is a step or a strong kink (slope change of
// either sign above kMildKink of the slopes: the user's knots, the alpha clamp). Mild kinks (the
// -ln(1 - alpha) refinement: slope ratio <= 1 + sqrt(8e-4 * 13.8) = 1.105) are exact along the
// lines only; where many of them make tau~ far from cubic over a run between seams (near alpha = 1)
// the worst is promoted to a seam (the cross-axis Gauss rules are exact for cubic tau~). Seams whose
// step + slope change * (field range) is below kSeamFloor * max tau~ are dropped, and so are seams
// within kSeamMerge * (field range) of the previous one (their curves nearly coincide).
constexpr double kMildKink = 0.15;
constexpr double kSeamFloor = 1e-4;
constexpr double kSeamMerge = 1e-4;
// A run is promoted while (area between tau~ and its cubic) / (mean tau~ * range) > kRunTolerance;
// the integration error is a fraction of that measure (docs/performance.md, Accuracy).
constexpr double kRunTolerance = 3e-4;
constexpr int kMaxPromoted = 32;
constexpr int kMaxSeams = 64;  // the work grows as seams^2

// Mean of tau~ over [lo, hi] (trapezoids between breakpoints: exact).
double MeanTau(const TauCurve& tau, double lo, double hi) {
  double sum = 0.0, x = lo, y = tau(lo);
  for (int i = tau.First(lo); i < tau.End(hi); ++i) {
    sum += 0.5 * (y + tau.Eval(i - 1, tau.X(i))) * (tau.X(i) - x);
    x = tau.X(i);
    y = tau.Y(i);
  }
  return (sum + 0.5 * (y + tau.LeftLimit(hi)) * (hi - x)) / (hi - lo);
}

// The field ranges on the two line-end faces u = 0, 1 (bilinear: their corner values). Only the
// shape of tau~ over these ranges matters across the lines: a line's interior part integrates to a
// smooth function of (p, q) whatever tau~ does there.
struct FaceRanges {
  double lo[2], hi[2];
  bool Contain(double x) const { return (x > lo[0] && x < hi[0]) || (x > lo[1] && x < hi[1]); }
};

// Mild breakpoints [i0, i1) strictly between two seams (or the range ends) at x0 < x1, with tau~'s
// right limit y0 at x0 and left limit y1 at x1; error: area between tau~ and the cubic through the
// run's ends and thirds inside the face ranges, worst: the breakpoint there farthest from it.
struct Run {
  double x0, y0, x1, y1;
  int i0, i1, worst = -1;
  double error = 0.0;
};

Run MakeRun(const TauCurve& tau, const FaceRanges& faces, double x0, double y0, double x1, double y1, int i0, int i1) {
  Run r{x0, y0, x1, y1, i0, i1};
  if (i1 <= i0) return r;
  double w = x1 - x0, y13 = tau(x0 + w / 3.0), y23 = tau(x0 + 2.0 * w / 3.0);
  // The cubic through t = 0, 1/3, 2/3, 1 (t = (x - x0) / w) in Newton form.
  double d1 = 3.0 * (y13 - y0), d2 = 4.5 * (y23 - 2.0 * y13 + y0), d3 = 4.5 * (y1 - 3.0 * y23 + 3.0 * y13 - y0);
  auto cubic = [&](double t) { return y0 + t * (d1 + (t - 1.0 / 3.0) * (d2 + (t - 2.0 / 3.0) * d3)); };
  double xPrev = x0, dPrev = 0.0, maxDev = 0.0;
  for (int i = i0; i <= i1; ++i) {
    double x = i < i1 ? tau.X(i) : x1, d = i < i1 ? std::fabs(tau.Y(i) - cubic((x - x0) / w)) : 0.0;
    if (faces.Contain(0.5 * (x + xPrev))) r.error += 0.5 * (d + dPrev) * (x - xPrev);
    if (d > maxDev && i < i1 && faces.Contain(x)) { maxDev = d; r.worst = i; }
    xPrev = x;
    dPrev = d;
  }
  if (r.worst < 0) r.error = 0.0;
  return r;
}

// Promotes mild breakpoints to seams, the worst run first (Douglas-Peucker against cubics).
void Promote(const TauCurve& tau, const FaceRanges& faces, double lo, double hi, std::vector<double>& seams) {
  static thread_local std::vector<Run> runs;
  runs.clear();
  for (size_t k = 0; k <= seams.size(); ++k) {
    double x0 = k == 0 ? lo : seams[k - 1], x1 = k == seams.size() ? hi : seams[k];
    runs.push_back(MakeRun(tau, faces, x0, tau(x0), x1, tau.LeftLimit(x1), tau.First(x0), tau.End(x1)));
  }
  auto less = [](const Run& a, const Run& b) { return a.error < b.error; };
  std::make_heap(runs.begin(), runs.end(), less);
  double limit = kRunTolerance * MeanTau(tau, lo, hi) * (hi - lo);
  for (int n = 0; n < kMaxPromoted && seams.size() < kMaxSeams && runs.front().error > limit; ++n) {
    std::pop_heap(runs.begin(), runs.end(), less);
    Run r = runs.back();
    runs.pop_back();
    double xm = tau.X(r.worst), ym = tau.Y(r.worst);
    seams.push_back(xm);
    runs.push_back(MakeRun(tau, faces, r.x0, r.y0, xm, ym, r.i0, r.worst));
    std::push_heap(runs.begin(), runs.end(), less);
    runs.push_back(MakeRun(tau, faces, xm, ym, r.x1, r.y1, r.worst + 1, r.i1));
    std::push_heap(runs.begin(), runs.end(), less);
  }
  std::sort(seams.begin(), seams.end());
}

// The steps and strong kinks inside (lo, hi), ascending.
std::vector<double>& StrongSeams(const TauCurve& tau, double lo, double hi, double maxTau) {
  static thread_local std::vector<double> seams;
  static thread_local std::vector<std::array<double, 2>> strong;  // strength, x
  strong.clear();
  int end = tau.End(hi), i = tau.First(lo);
  for (double mL = tau.Slope(i - 1), mR; i < end; mL = mR) {
    int last = i;
    while (last + 1 < tau.Size() && tau.X(last + 1) == tau.X(i)) ++last;
    double step = std::fabs(tau.Y(last) - tau.Y(i));
    mR = tau.Slope(last);
    double kink = std::fabs(mR - mL), strength = step + kink * (hi - lo);
    bool mild = step == 0.0 && mL * mR > 0.0 && kink <= kMildKink * std::max(std::fabs(mL), std::fabs(mR));
    bool apart = strong.empty() || tau.X(i) - strong.back()[1] > kSeamMerge * (hi - lo);
    if (!mild && apart && strength > kSeamFloor * maxTau) strong.push_back({strength, tau.X(i)});
    i = last + 1;
  }
  if (strong.size() > kMaxSeams) {  // keep the strongest
    std::nth_element(strong.begin(), strong.begin() + kMaxSeams, strong.end(), std::greater<>());
    strong.resize(kMaxSeams);
  }
  seams.clear();
  for (const auto& s : strong) seams.push_back(s[1]);
  std::sort(seams.begin(), seams.end());
  return seams;
}

// The field at corner (end along axis, a and b along the next two axes).
double Corner(const Hex& h, int axis, int end, int a, int b) {
  int i[3];
  i[axis] = end;
  i[(axis + 1) % 3] = a;
  i[(axis + 2) % 3] = b;
  return h.f[i[0]][i[1]][i[2]];
}

FaceRanges FacesAcross(const Hex& h, int axis) {
  FaceRanges r;
  for (int end = 0; end < 2; ++end) {
    r.lo[end] = INFINITY;
    r.hi[end] = -INFINITY;
    for (int a = 0; a < 2; ++a)
      for (int b = 0; b < 2; ++b) {
        r.lo[end] = std::min(r.lo[end], Corner(h, axis, end, a, b));
        r.hi[end] = std::max(r.hi[end], Corner(h, axis, end, a, b));
      }
  }
  return r;
}

// The line axis: seams matter only where they meet the two faces across it, so the axis whose
// end faces hold the fewest seams in their field ranges; ties go to the most field change.
int LineAxis(const Hex& h, const std::vector<double>& seams) {
  int best = 0;
  double bestCost = INFINITY;
  for (int axis = 0; axis < 3; ++axis) {
    FaceRanges faces = FacesAcross(h, axis);
    double count = 0.0, change = 0.0;
    for (double P : seams)
      for (int end = 0; end < 2; ++end) count += P > faces.lo[end] && P < faces.hi[end];
    for (int a = 0; a < 2; ++a)
      for (int b = 0; b < 2; ++b) change += std::fabs(Corner(h, axis, 1, a, b) - Corner(h, axis, 0, a, b));
    double cost = count - 1e-3 * change / (h.hi - h.lo);  // change / range <= 4
    if (cost < bestCost) { bestCost = cost; best = axis; }
  }
  return best;
}

// ---- hexahedra: line integrals -------------------------------------------------------------

// tau~ over the field range [lo, hi] as local pieces in double: local breakpoint i is the i-th
// inside (lo, hi), local piece i ends at it (piece K at hi). A line crossing many breakpoints uses
// prefix moments of tau~ (t - lo)^j (O(log K) instead of O(K)); their rounding error grows as
// eps (range / line range)^3, so only for lines spanning >= 1/64 of the range.
class RangeTau {
 public:
  RangeTau(const TauCurve& tau, double lo, double hi)
      : lo_(lo), width_(hi - lo), x_(Buffers().x), base_(Buffers().base), value_(Buffers().value),
        slope_(Buffers().slope), moments_(Buffers().moments) {
    int k0 = tau.First(lo);
    k_ = tau.End(hi) - k0;
    x_.resize(k_);
    base_.resize(k_ + 1);
    value_.resize(k_ + 1);
    slope_.resize(k_ + 1);
    for (int i = 0; i <= k_; ++i) {
      int j = k0 - 1 + i;  // global piece
      base_[i] = i == 0 ? lo : tau.X(j);
      value_[i] = tau.Eval(j, base_[i]);
      slope_[i] = tau.Slope(j);
      if (i < k_) x_[i] = tau.X(k0 + i);
    }
    moments_.clear();
    if (k_ <= kDirectMax) return;
    moments_.resize(k_);
    moments_[0] = {0.0, 0.0, 0.0};
    for (int i = 1; i < k_; ++i) {
      moments_[i] = moments_[i - 1];
      for (int j = 0; j < 3; ++j) moments_[i][j] += Simpson(i, x_[i - 1], x_[i], lo, j == 0, j == 1, j == 2);
    }
  }

  // integral over u in [u0, u1] of tau~(A + B u) |d0 + d1 u + d2 u^2|, the quadratic of one sign.
  double Line(double A, double B, double u0, double u1, double d0, double d1, double d2) const {
    auto D = [&](double u) { return std::fabs(d0 + u * (d1 + u * d2)); };
    double sl = std::min(A + B * u0, A + B * u1), sh = std::max(A + B * u0, A + B * u1);
    int ka = static_cast<int>(std::upper_bound(x_.begin(), x_.end(), sl) - x_.begin());
    int kb = static_cast<int>(std::lower_bound(x_.begin() + ka, x_.end(), sh) - x_.begin());  // inside: [ka, kb)
    if (ka == kb) return Gauss2(ka, A, B, u0, u1, D);
    if (kb - ka > kDirectMax && !moments_.empty() && 64.0 * (sh - sl) >= width_)
      return Moments(ka, kb, B, u0, u1, d0, d1, d2, sl, sh);
    double sum = 0.0, uPrev = B > 0 ? u0 : u1;  // walk the pieces upwards in s
    for (int k = ka; k <= kb; ++k) {
      double uNext = k < kb ? (x_[k] - A) / B : (B > 0 ? u1 : u0);
      sum += Gauss2(k, A, B, std::min(uPrev, uNext), std::max(uPrev, uNext), D);
      uPrev = uNext;
    }
    return sum;
  }

 private:
  static constexpr int kDirectMax = 8;

  double Eval(int i, double t) const { return value_[i] + slope_[i] * (t - base_[i]); }

  // 2-point Gauss in u on local piece i: exact for tau~ linear times the quadratic.
  template <class F>
  double Gauss2(int i, double A, double B, double u0, double u1, const F& D) const {
    double w = u1 - u0;
    if (!(w > 0.0)) return 0.0;
    double ua = u0 + kG2 * w, ub = u1 - kG2 * w;
    return 0.5 * w * (Eval(i, A + B * ua) * D(ua) + Eval(i, A + B * ub) * D(ub));
  }

  // Simpson on local piece i over [c, e] of tau~(t) (c0 + c1 (t - a) + c2 (t - a)^2): exact (cubic).
  double Simpson(int i, double c, double e, double a, double c0, double c1, double c2) const {
    auto f = [&](double t) { double x = t - a; return Eval(i, t) * (c0 + x * (c1 + x * c2)); };
    return (e - c) / 6.0 * (f(c) + 4.0 * f(0.5 * (c + e)) + f(e));
  }

  // The line in s = A + B u: du = ds / |B| and D(u) = D(ua) + D'(ua) (s - sl) / B + d2 (s - sl)^2 / B^2.
  double Moments(int ka, int kb, double B, double u0, double u1, double d0, double d1, double d2,
                 double sl, double sh) const {
    double ua = B > 0 ? u0 : u1;
    double c0 = d0 + ua * (d1 + ua * d2), c1 = (d1 + 2.0 * d2 * ua) / B, c2 = d2 / (B * B);
    double dl = sl - lo_;  // the same polynomial in (s - lo)
    double e0 = c0 - c1 * dl + c2 * dl * dl, e1 = c1 - 2.0 * c2 * dl, e2 = c2;
    const std::array<double, 3>& m0 = moments_[ka];
    const std::array<double, 3>& m1 = moments_[kb - 1];
    double mid = e0 * (m1[0] - m0[0]) + e1 * (m1[1] - m0[1]) + e2 * (m1[2] - m0[2]);
    double sum = Simpson(ka, sl, x_[ka], sl, c0, c1, c2) + mid + Simpson(kb, x_[kb - 1], sh, sl, c0, c1, c2);
    return std::fabs(sum) / std::fabs(B);
  }

  // Per-thread arrays, reused by the one RangeTau alive at a time.
  struct Storage {
    std::vector<double> x, base, value, slope;
    std::vector<std::array<double, 3>> moments;
  };
  static Storage& Buffers() {
    static thread_local Storage storage;
    return storage;
  }

  double lo_, width_;
  int k_;                                        // breakpoints inside (lo, hi)
  std::vector<double>& x_;                       // [k_] their positions
  std::vector<double>&base_, &value_, &slope_;   // [k_ + 1] pieces: tau~ = value + slope (t - base)
  std::vector<std::array<double, 3>>& moments_;  // [k_][j]: integral from x_[0] to x_[i] of tau~ (t - lo)^j
};

// Quadratic Lagrange weights at nodes 0, 1/2, 1.
std::array<double, 3> Lagrange3(double x) {
  return {2.0 * (x - 0.5) * (x - 1.0), -4.0 * x * (x - 1.0), 2.0 * x * (x - 0.5)};
}

// Roots of d0 + d1 u + d2 u^2 strictly inside (0, 1) into roots[0..1], ascending; returns their number.
int QuadraticRoots(double d0, double d1, double d2, double roots[2]) {
  int n = 0;
  auto add = [&](double u) { if (u > 0.0 && u < 1.0) roots[n++] = u; };
  double scale = std::fabs(d0) + std::fabs(d1) + std::fabs(d2);
  if (!(scale > 0.0)) return 0;
  if (std::fabs(d2) <= 1e-12 * scale) {
    if (d1 != 0.0) add(-d0 / d1);
    return n;
  }
  double disc = d1 * d1 - 4.0 * d2 * d0;
  if (disc < 0.0) return 0;
  double qq = -0.5 * (d1 + std::copysign(std::sqrt(disc), d1));
  add(qq / d2);
  if (qq != 0.0) add(d0 / qq);
  if (n == 2 && roots[0] > roots[1]) std::swap(roots[0], roots[1]);
  return n;
}

// Gauss-Legendre rules on [0, 1]. A cross-axis piece of width w gets more points the wider it is
// (thin ones lie between close seams); its share of the error falls as w^(2n+1).
struct GaussRule {
  int n;
  double x[4], w[4];
};
constexpr GaussRule kGauss1{1, {0.5}, {1.0}};
constexpr GaussRule kGauss2{2, {kG2, 1.0 - kG2}, {0.5, 0.5}};
constexpr GaussRule kGauss3{3, {0.11270166537925831148, 0.5, 0.88729833462074168852}, {5.0 / 18.0, 8.0 / 18.0, 5.0 / 18.0}};
constexpr GaussRule kGauss4{4,
                            {0.06943184420297371239, 0.33000947820757186760, 0.66999052179242813240, 0.93056815579702628761},
                            {0.17392742256872692869, 0.32607257743127307131, 0.32607257743127307131, 0.17392742256872692869}};
// Without seams the integrand is smooth over the whole square (tau~ near cubic): 3 points suffice.
const GaussRule& RuleFor(double w, bool seams) {
  return w < 0.001 ? kGauss1 : w < 0.03 ? kGauss2 : w < 0.3 || !seams ? kGauss3 : kGauss4;
}

// Lines along reference axis u; p, q are the other two axes.
class LineRule {
 public:
  LineRule(const RangeTau& range, const Hex& h, int axis) : range_(range) {
    double nodal[3][3][3];
    NodalDetJ(h, nodal);
    for (int iu = 0; iu < 3; ++iu)
      for (int ip = 0; ip < 3; ++ip)
        for (int iq = 0; iq < 3; ++iq) {
          int i[3];
          Place(axis, iu, ip, iq, i);
          c_[iu][ip][iq] = nodal[i[0]][i[1]][i[2]];
          if (iu < 2 && ip < 2 && iq < 2) f_[iu][ip][iq] = h.f[i[0]][i[1]][i[2]];
        }
  }

  // The integral over the cube: q is cut where a seam meets a u-face edge along q, p (per q) where
  // it meets a u-face line; on each piece the line integral is smooth.
  double Integrate(const std::vector<double>& seams) const {
    static thread_local std::vector<double> qc, pc;
    qc.assign({0.0, 1.0});
    for (double P : seams) {
      for (int ip = 0; ip < 2; ++ip) SeamCuts(f_[0][ip][0], f_[0][ip][1], f_[1][ip][0], f_[1][ip][1], P, qc);
      ConeCuts(P, qc);
    }
    std::sort(qc.begin(), qc.end());
    double sum = 0.0;
    for (size_t a = 0; a + 1 < qc.size(); ++a) {
      double q0 = qc[a], dq = qc[a + 1] - q0;
      const GaussRule& gq = RuleFor(dq, !seams.empty());
      for (int g = 0; g < gq.n; ++g) {
        Slice sl = MakeSlice(q0 + gq.x[g] * dq);
        pc.assign({0.0, 1.0});
        for (double P : seams) SeamCuts(sl.e[0][0], sl.e[0][1], sl.e[1][0], sl.e[1][1], P, pc);
        std::sort(pc.begin(), pc.end());
        double inner = 0.0;
        for (size_t b = 0; b + 1 < pc.size(); ++b) {
          double dp = pc[b + 1] - pc[b];
          const GaussRule& gp = RuleFor(dp, !seams.empty());
          for (int k = 0; k < gp.n; ++k) inner += gp.w[k] * dp * Line(sl, pc[b] + gp.x[k] * dp);
        }
        sum += gq.w[g] * dq * inner;
      }
    }
    return sum;
  }

 private:
  // The plane q = const: det J at nodes (u, p) in {0, 1/2, 1}^2, field lines e[u][p] at p = 0, 1.
  struct Slice {
    double c[3][3], e[2][2];
  };

  static double Lerp(double a, double b, double t) { return a + (b - a) * t; }

  // (u, p, q) indices -> (r, s, t) indices.
  static void Place(int axis, int iu, int ip, int iq, int i[3]) {
    i[axis] = iu;
    i[axis == 0 ? 1 : 0] = ip;
    i[axis == 2 ? 1 : 2] = iq;
  }

  // Cuts along x in [0, 1] where seam P crosses the field on the faces' lines A0 = a0 + (b0 - a0) x
  // and A1 = a1 + (b1 - a1) x. Next to a crossing the line integral varies on the scale over which
  // the crossing sweeps the line, |A1 - A0| / (|A0'| + |A1'|) (small for lines nearly inside the
  // isosurface): cuts graded on that scale resolve it.
  static void SeamCuts(double a0, double b0, double a1, double b1, double P, std::vector<double>& cuts) {
    double slopes = std::fabs(b0 - a0) + std::fabs(b1 - a1);
    for (int iu = 0; iu < 2; ++iu) {
      double a = iu ? a1 : a0, b = iu ? b1 : b0;
      if (!((a - P) * (b - P) < 0.0)) continue;
      double x = (P - a) / (b - a), B = (a1 - a0) + (b1 - a1 - b0 + a0) * x;
      cuts.push_back(x);
      for (double g = 1.0; g < 20.0; g *= 4.0)
        for (double c : {x - g * std::fabs(B) / slopes, x + g * std::fabs(B) / slopes})
          if (std::fabs(c - x) < 0.3 && c > 0.0 && c < 1.0) cuts.push_back(c);
    }
  }

  // Where a seam's curves on both faces meet, the line lies in the isosurface and the line integral
  // has a cone point (homogeneous of degree 1); q is cut there and graded around it.
  void ConeCuts(double P, std::vector<double>& cuts) const {
    auto coeffs = [&](int iu, double& a, double& b, double& c, double& d) {  // a + b p + c q + d p q
      a = f_[iu][0][0];
      b = f_[iu][1][0] - a;
      c = f_[iu][0][1] - a;
      d = f_[iu][1][1] - f_[iu][1][0] - f_[iu][0][1] + a;
    };
    double a0, b0, c0, d0, a1, b1, c1, d1;
    coeffs(0, a0, b0, c0, d0);
    coeffs(1, a1, b1, c1, d1);
    double ea = a1 - a0, eb = b1 - b0, ec = c1 - c0, ed = d1 - d0;  // B = A1 - A0
    // A0 = P gives p = (P - a0 - c0 q) / (b0 + d0 q); then B = 0 is quadratic in q.
    double roots[2];
    int n = QuadraticRoots(ea * b0 + eb * (P - a0), ea * d0 + ec * b0 + ed * (P - a0) - eb * c0, ec * d0 - ed * c0, roots);
    for (int i = 0; i < n; ++i) {
      double q = roots[i], m = b0 + d0 * q, p = m != 0.0 ? (P - a0 - c0 * q) / m : -1.0;
      if (!(p > 0.0 && p < 1.0)) continue;
      cuts.push_back(q);
      for (double delta : {0.1, 0.02, 0.004})
        for (double c : {q - delta, q + delta})
          if (c > 0.0 && c < 1.0) cuts.push_back(c);
    }
  }

  Slice MakeSlice(double q) const {
    Slice sl;
    auto lq = Lagrange3(q);
    for (int iu = 0; iu < 3; ++iu)
      for (int ip = 0; ip < 3; ++ip)
        sl.c[iu][ip] = c_[iu][ip][0] * lq[0] + c_[iu][ip][1] * lq[1] + c_[iu][ip][2] * lq[2];
    for (int iu = 0; iu < 2; ++iu)
      for (int ip = 0; ip < 2; ++ip) sl.e[iu][ip] = Lerp(f_[iu][ip][0], f_[iu][ip][1], q);
    return sl;
  }

  // integral over u in [0, 1] of tau~(A + B u) |D(u)| at p in the slice, split at det J's roots.
  double Line(const Slice& sl, double p) const {
    auto lp = Lagrange3(p);
    double D[3];
    for (int iu = 0; iu < 3; ++iu) D[iu] = sl.c[iu][0] * lp[0] + sl.c[iu][1] * lp[1] + sl.c[iu][2] * lp[2];
    double d0 = D[0], d1 = -3.0 * D[0] + 4.0 * D[1] - D[2], d2 = 2.0 * D[0] - 4.0 * D[1] + 2.0 * D[2];
    double A = Lerp(sl.e[0][0], sl.e[0][1], p), A1 = Lerp(sl.e[1][0], sl.e[1][1], p);
    double cuts[4] = {0.0};
    int n = 1 + QuadraticRoots(d0, d1, d2, cuts + 1);
    cuts[n++] = 1.0;
    double sum = 0.0;
    for (int i = 0; i + 1 < n; ++i) sum += range_.Line(A, A1 - A, cuts[i], cuts[i + 1], d0, d1, d2);
    return sum;
  }

  const RangeTau& range_;
  double c_[3][3][3];  // signed det J at (u, p, q) in {0, 1/2, 1}^3 (det J is triquadratic)
  double f_[2][2][2];  // corner field [u][p][q]
};

double IntegrateHex(const TransferFunction& tf, const Hex& h) {
  TauCurve tau(tf.Tables());
  if (tau.First(h.lo) >= tau.End(h.hi)) return GaussHex(tau, h);  // no breakpoint inside
  double maxTau = tf.MaxTau(h.lo, h.hi);
  if (!(maxTau > 0.0)) return 0.0;
  std::vector<double>& seams = StrongSeams(tau, h.lo, h.hi, maxTau);
  int axis = LineAxis(h, seams);
  Promote(tau, FacesAcross(h, axis), h.lo, h.hi, seams);
  RangeTau range(tau, h.lo, h.hi);
  return LineRule(range, h, axis).Integrate(seams);
}

}  // namespace

double MeanTauOverTetrahedron(const TransferFunction& tf, double s0, double s1, double s2, double s3) {
  TauCurve tau(tf.Tables());
  double s[4] = {Sane(s0), Sane(s1), Sane(s2), Sane(s3)};
  std::sort(s, s + 4);
  double W = s[3] - s[0];
  if (!(W > 0.0)) return std::max(0.0, tau(s[0]));
  // The density of the field value over the tet is the quadratic B-spline with knots s0..s3: on
  // [s0, s1] 3 (t - s0)^2 / ((s1 - s0)(s2 - s0)(s3 - s0)), on [s2, s3] its mirror image, and on
  // [s1, s2] (Cox-de Boor) 3/W [(t - s0)(s2 - t) / ((s2 - s0)(s2 - s1)) + (s3 - t)(t - s1) /
  // ((s3 - s1)(s2 - s1))], whose mid value below needs no division by s2 - s1.
  double h1 = s[1] - s[0], h2 = s[2] - s[1], h3 = s[3] - s[2];
  double p1 = h1 > 0.0 ? 3.0 * h1 / ((s[2] - s[0]) * W) : 0.0;  // p(s1)
  double p2 = h3 > 0.0 ? 3.0 * h3 / ((s[3] - s[1]) * W) : 0.0;  // p(s2)
  double sum = 0.0, mass = 0.0;
  auto add = [&](const DensityPiece& d) {
    sum += IntegratePiece(tau, d);
    mass += (d.b - d.a) / 6.0 * (d.pa + 4.0 * d.pm + d.pb);
  };
  if (h1 > 0.0) add({s[0], s[1], 0.0, 0.25 * p1, p1});
  if (h2 > 0.0) {
    double tm = 0.5 * (s[1] + s[2]);
    add({s[1], s[2], p1, 1.5 / W * ((tm - s[0]) / (s[2] - s[0]) + (s[3] - tm) / (s[3] - s[1])), p2});
  }
  if (h3 > 0.0) add({s[2], s[3], p2, 0.25 * p2, 0.0});
  double mean = mass > 0.0 ? sum / mass : tau(s[0]);  // mass is 1 up to rounding
  return std::isfinite(mean) ? std::max(0.0, mean) : 0.0;
}

// A tangled cell (det J changes sign) is split into the 8 octants of its reference cube, each again
// a trilinear hex (the map restricted to an octant is trilinear, and so is the field), until det J
// keeps one sign at the octant's 27 nodes or kTangledDepth levels: |det J| is no polynomial where it
// changes sign, so the rules of IntegrateHex are exact only away from that surface. Only the octants
// the surface crosses split again, so a level costs about 4x the one before.
constexpr int kTangledDepth = 5;

bool DetJChangesSign(const Hex& h) {
  double d[3][3][3];
  NodalDetJ(h, d);
  bool positive = false, negative = false;
  for (auto& plane : d)
    for (auto& row : plane)
      for (double x : row) positive |= x > 0, negative |= x < 0;
  return positive && negative;
}

double IntegrateUntangled(const TransferFunction& tf, const Hex& h, int depth) {
  if (depth >= kTangledDepth || !DetJChangesSign(h)) return IntegrateHex(tf, h);
  double sum = 0.0;
  for (int o = 0; o < 8; ++o) {
    float v[24], sv[8];
    for (int i = 0; i < 8; ++i) {
      const double r = 0.5 * ((o & 1) + kCorner[i][0]), s = 0.5 * (((o >> 1) & 1) + kCorner[i][1]),
                   t = 0.5 * (((o >> 2) & 1) + kCorner[i][2]);
      float N[8], dN[24];
      device::HexShape(float(r), float(s), float(t), N, dN);
      for (int k = 0; k < 3; ++k) {
        float x = 0.0f;
        for (int n = 0; n < 8; ++n) x += N[n] * h.v[3 * n + k];
        v[3 * i + k] = x;
      }
      sv[i] = float(Trilinear(h.f, r, s, t));
    }
    sum += IntegrateUntangled(tf, MakeHex(PBVR_KIND_HEXAHEDRON, v, sv, 0.0), depth + 1);
  }
  return sum;
}

double IntegrateTauOverCell(const TransferFunction& tf, uint8_t kind, const float* v, const float* sv,
                            double cellValue) {
  double result;
  if (kind == PBVR_KIND_TETRA) {
    double mean = sv ? MeanTauOverTetrahedron(tf, sv[0], sv[1], sv[2], sv[3])
                     : std::max(0.0, TauCurve(tf.Tables())(Sane(cellValue)));
    result = device::TetraAbsDetJ(v) / 6.0 * mean;
  } else if (kind == PBVR_KIND_HEXAHEDRON || kind == PBVR_KIND_WEDGE) {
    result = IntegrateUntangled(tf, MakeHex(kind, v, sv, cellValue), 0);
  } else {
    throw std::invalid_argument("IntegrateTauOverCell: unknown cell kind " + std::to_string(kind));
  }
  return std::isfinite(result) ? std::max(0.0, result) : 0.0;
}

double ApproximateTauIntegral(const TransferFunction& tf, uint8_t kind, const float* v, const float* sv,
                              double cellValue) {
  const TauCurve tau(tf.Tables());
  auto at = [&](double s) { return std::max(0.0, tau(Sane(s))); };
  double result;
  if (kind == PBVR_KIND_TETRA) {
    const double mean = sv ? 0.25 * (at(sv[0]) + at(sv[1]) + at(sv[2]) + at(sv[3])) : at(cellValue);
    result = device::TetraAbsDetJ(v) / 6.0 * mean;
  } else if (kind == PBVR_KIND_HEXAHEDRON || kind == PBVR_KIND_WEDGE) {
    const Hex h = MakeHex(kind, v, sv, cellValue);
    result = 0.0;
    for (int q = 0; q < 8; ++q) {
      double r = q & 1 ? 1 - kG2 : kG2, s = q & 2 ? 1 - kG2 : kG2, t = q & 4 ? 1 - kG2 : kG2;
      result += at(Trilinear(h.f, r, s, t)) * std::fabs(DetJ(h, float(r), float(s), float(t)));
    }
    result /= 8.0;
  } else {
    throw std::invalid_argument("ApproximateTauIntegral: unknown cell kind " + std::to_string(kind));
  }
  return std::isfinite(result) ? std::max(0.0, result) : 0.0;
}

void TauCentroid(uint8_t kind, const float* v, int n, const float* tauAt, float out[3]) {
  const double beta = kind == PBVR_KIND_TETRA ? 0.2 : kind == PBVR_KIND_WEDGE ? 0.3 : 1.0 / 3.0;
  double c[3] = {0, 0, 0}, m[3] = {0, 0, 0}, weight = 0;
  int distinct = 0;
  for (int i = 0; i < n; ++i) {
    bool repeated = false;  // a collapsed node (a pyramid's apex, stored as a hex) counts once
    for (int j = 0; j < i && !repeated; ++j)
      repeated = v[3 * i] == v[3 * j] && v[3 * i + 1] == v[3 * j + 1] && v[3 * i + 2] == v[3 * j + 2];
    if (repeated) continue;
    ++distinct;
    const double t = std::isfinite(tauAt[i]) ? std::max(0.0f, tauAt[i]) : 0.0;
    weight += t;
    for (int k = 0; k < 3; ++k) {
      c[k] += v[3 * i + k];
      m[k] += t * v[3 * i + k];
    }
  }
  for (int k = 0; k < 3; ++k) {
    c[k] /= distinct;
    out[k] = float(weight > 0 ? c[k] + beta * (m[k] / weight - c[k]) : c[k]);
  }
}

}  // namespace pbvr
