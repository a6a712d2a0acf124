// The integral of tau~(s(x)) over a cell. Tetrahedra: exact, from the quadratic B-spline density
// of a linear field. Hexahedra (wedges as hexes with a collapsed edge): 2x2x2 Gauss, exact when no
// breakpoint of tau~ lies inside the cell's field range; otherwise exact along lines of one axis
// (the field is linear and det J quadratic on each) with Gauss rules across, split at the curves
// where strong breakpoints meet the faces so that every Gauss piece integrates a smooth function.
#include "node/CountIntegral.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <stdexcept>
#include <vector>

#include "node/DeviceMath.h"


namespace pbvr {
namespace {

// Breakpoints of tau~ inside a hex's field range are either seams (steps and strong kinks, mostly
// the user's knots): their curves on the line-end faces split the cross-axis Gauss pieces; or mild
// kinks (one-signed slope change below kMildKink of the slopes, like the -ln(1 - alpha) refinement,
// whose ratio is <= 1 + sqrt(8e-4 * 13.8) = 1.105), integrated exactly along the lines only. The
// cross-axis error from mild kinks falls as 1/Q^3 with Q x Q panels; Q follows from their total
// slope change (see CrossPanels). Seams whose step + slope change * (field range) is below
// kSeamFloor * (max tau~ over the range) are dropped, and so are seams closer than kSeamMerge *
// (field range) to the previous one (their curves nearly coincide: e.g. the alpha clamp by a knot
// at alpha = 1).
constexpr double kMildKink = 0.15;
constexpr double kSeamFloor = 1e-4;
constexpr double kSeamMerge = 1e-4;
#ifndef PBVR_MILD_ERROR
#define PBVR_MILD_ERROR 1.0
#endif
constexpr double kMildError = PBVR_MILD_ERROR;  // relative cross-axis error of mild kinks with Q = 1, per unit
                                   // of (their slope change * field range / max tau~)
constexpr double kCrossTolerance = 1e-6;
constexpr int kMaxPanels = 8;
#ifndef PBVR_RUN_TOL
#define PBVR_RUN_TOL 1e-4
#endif
#ifndef PBVR_MAX_PROMOTED
#define PBVR_MAX_PROMOTED 8
#endif
constexpr double kRunTolerance = PBVR_RUN_TOL;
constexpr int kMaxPromoted = PBVR_MAX_PROMOTED;

// tau~ in double over the float tables: the kernels' breakpoints and values, clamped outside.
class TauCurve {
 public:
  explicit TauCurve(const TransferTables& t)
      : xs_(t.tauS.data()), ys_(t.tauV.data()), n_(static_cast<int>(t.tauS.size())) {}
  int Size() const { return n_; }
  double X(int i) const { return xs_[i]; }
  const float* Xs() const { return xs_; }
  double Y(int i) const { return ys_[i]; }
  // The linear piece j holding t: -1 below xs[0], n-1 from xs[n-1] on, else xs[j] <= t < xs[j+1].
  int Piece(double t) const {
    return static_cast<int>(std::upper_bound(xs_, xs_ + n_, t, [](double a, float x) { return a < x; }) - xs_) - 1;
  }
  // Piece j at t (its linear extension).
  double Eval(int j, double t) const {
    if (j < 0) return ys_[0];
    if (j >= n_ - 1) return ys_[n_ - 1];
    double x0 = xs_[j], x1 = xs_[j + 1];
    return ys_[j] + (t - x0) / (x1 - x0) * (static_cast<double>(ys_[j + 1]) - ys_[j]);
  }
  double operator()(double t) const { return Eval(Piece(t), t); }
  // Slope of piece j (0 outside the table).
  double Slope(int j) const {
    if (j < 0 || j >= n_ - 1) return 0.0;
    return (static_cast<double>(ys_[j + 1]) - ys_[j]) / (static_cast<double>(xs_[j + 1]) - xs_[j]);
  }

 private:
  const float* xs_;
  const float* ys_;
  int n_;
};

// Clamps non-finite or huge field values so that every product below stays finite (NaN -> 0).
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

// ---- hexahedra -----------------------------------------------------------------------------

constexpr double kG2 = 0.21132486540518711775;  // 2-point Gauss-Legendre on [0, 1]: 1/2 -+ 1/(2 sqrt 3)

// Gauss-Legendre rules on [0, 1].
struct GaussRule {
  int n;
  double x[3], w[3];
};
constexpr GaussRule kGauss1{1, {0.5}, {1.0}};
constexpr GaussRule kGauss2{2, {kG2, 1.0 - kG2}, {0.5, 0.5}};
constexpr GaussRule kGauss3{3, {0.11270166537925831148, 0.5, 0.88729833462074168852}, {5.0 / 18.0, 8.0 / 18.0, 5.0 / 18.0}};

// Points for a cross-axis piece of width w (of 1): a piece's share of the error falls as w^(2n+1).
#ifndef PBVR_W1
#define PBVR_W1 0.01
#endif
#ifndef PBVR_W2
#define PBVR_W2 0.1
#endif
const GaussRule& RuleFor(double w) { return w < PBVR_W1 ? kGauss1 : w < PBVR_W2 ? kGauss2 : kGauss3; }

// VTK hex node i sits at reference corner (kCorner[i][0], kCorner[i][1], kCorner[i][2]).
constexpr int kCorner[8][3] = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}, {0, 0, 1}, {1, 0, 1}, {1, 1, 1}, {0, 1, 1}};

// A hexahedron, or a wedge as the hex (0,1,2,2,3,4,5,5): its trilinear map is the wedge map after the
// Duffy map (r, s) -> (r (1 - s), s), whose Jacobian 1 - s makes the two integrals equal.
struct Hex {
  float v[24];           // nodes relative to node 0 (det J is translation invariant)
  double f[2][2][2];     // field at the corners [r][s][t]
  double lo, hi;         // field range
};

Hex MakeHex(uint8_t kind, const float* v, const float* sv, double cellValue) {
  static constexpr int kWedgeAsHex[8] = {0, 1, 2, 2, 3, 4, 5, 5};
  Hex h;
  bool wedge = kind == PBVR_KIND_WEDGE;
  h.lo = INFINITY;
  h.hi = -INFINITY;
  for (int i = 0; i < 8; ++i) {
    int src = wedge ? kWedgeAsHex[i] : i;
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

// Quadratic Lagrange weights at nodes 0, 1/2, 1.
std::array<double, 3> Lagrange3(double x) {
  return {2.0 * (x - 0.5) * (x - 1.0), -4.0 * x * (x - 1.0), 2.0 * x * (x - 0.5)};
}

// Roots of d0 + d1 u + d2 u^2 strictly inside (0, 1) into roots[0..1]; returns their number.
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
  return n;
}

// tau~ over a cell's field range [lo, hi] for line integrals, as local pieces in double. Local
// breakpoint i is the i-th inside (lo, hi); local piece i ends at it (piece K ends at hi). A line
// crossing many breakpoints uses prefix moments of tau~ (t - lo)^j (O(log K) instead of O(K)),
// whose rounding error grows as eps (range / line range)^3: only for lines spanning >= 1/64 of it.
class RangeTau {
 public:
  RangeTau(const TauCurve& tau, double lo, double hi) : lo_(lo), width_(hi - lo) {
    int k0 = tau.Piece(lo) + 1, k1 = tau.Piece(std::nextafter(hi, -INFINITY)) + 1;
    k_ = k1 - k0;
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

  double lo_, width_;
  int k_;                                       // breakpoints inside (lo, hi)
  std::vector<double> x_;                       // [k_] their positions
  std::vector<double> base_, value_, slope_;    // [k_ + 1] pieces: tau~ = value + slope (t - base)
  std::vector<std::array<double, 3>> moments_;  // [k_][j]: integral from x_[0] to x_[i] of tau~ (t - lo)^j
};

// Lines along one reference axis u (the one with most field variation); p, q are the other two.
class LineRule {
 public:
  LineRule(const RangeTau& range, const Hex& h, int axis) : range_(range) {
    for (int iu = 0; iu < 3; ++iu)
      for (int ip = 0; ip < 3; ++ip)
        for (int iq = 0; iq < 3; ++iq) {
          int i[3];
          Place(axis, iu, ip, iq, i);
          c_[iu][ip][iq] = DetJ(h, 0.5f * i[0], 0.5f * i[1], 0.5f * i[2]);
        }
    for (int iu = 0; iu < 2; ++iu)
      for (int ip = 0; ip < 2; ++ip)
        for (int iq = 0; iq < 2; ++iq) {
          int i[3];
          Place(axis, iu, ip, iq, i);
          f_[iu][ip][iq] = h.f[i[0]][i[1]][i[2]];
        }
  }

  // The integral over the cube: panels x panels cross-axis panels, split further where the seams
  // (ascending breakpoints) meet the line-end faces u = 0, 1. Each piece is smooth; thin ones (next
  // to close seams) get fewer Gauss points.
  double Integrate(const std::vector<double>& seams, int panels) const {
    static thread_local std::vector<double> qc, pc;
    Uniform(panels, qc);
    for (double P : seams)
      for (int iu = 0; iu < 2; ++iu)
        for (int ip = 0; ip < 2; ++ip) Crossing(f_[iu][ip][0], f_[iu][ip][1], P, qc);
    std::sort(qc.begin(), qc.end());
    double sum = 0.0;
    for (size_t a = 0; a + 1 < qc.size(); ++a) {
      double q0 = qc[a], dq = qc[a + 1] - q0;
      const GaussRule& gq = RuleFor(dq);
      for (int g = 0; g < gq.n; ++g) {
        Slice sl = MakeSlice(q0 + gq.x[g] * dq);
        Uniform(panels, pc);
        for (double P : seams)
          for (int iu = 0; iu < 2; ++iu) Crossing(sl.e[iu][0], sl.e[iu][1], P, pc);
        std::sort(pc.begin(), pc.end());
        double inner = 0.0;
        for (size_t b = 0; b + 1 < pc.size(); ++b) {
          double dp = pc[b + 1] - pc[b];
          const GaussRule& gp = RuleFor(dp);
          for (int k = 0; k < gp.n; ++k) inner += gp.w[k] * dp * Line(sl, pc[b] + gp.x[k] * dp);
        }
        sum += gq.w[g] * dq * inner;
      }
    }
    return sum;
  }

 private:
  static double Lerp(double a, double b, double t) { return a + (b - a) * t; }
  static void Uniform(int n, std::vector<double>& c) {
    c.resize(n + 1);
    for (int i = 0; i <= n; ++i) c[i] = static_cast<double>(i) / n;
  }

  // (u, p, q) indices -> (r, s, t) indices for the chosen axis.
  static void Place(int axis, int iu, int ip, int iq, int i[3]) {
    if (axis == 0) { i[0] = iu; i[1] = ip; i[2] = iq; }
    else if (axis == 1) { i[0] = ip; i[1] = iu; i[2] = iq; }
    else { i[0] = ip; i[1] = iq; i[2] = iu; }
  }

  // Where a - (a - b) x crosses P for x in (0, 1).
  static void Crossing(double a, double b, double P, std::vector<double>& cuts) {
    if ((a - P) * (b - P) < 0.0) cuts.push_back((P - a) / (b - a));
  }

  // The plane q = const: det J at nodes (u, p) in {0, 1/2, 1}^2 and the field's face lines
  // e[u][p] at p = 0, 1.
  struct Slice {
    double c[3][3], e[2][2];
  };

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

  // integral over u in [0, 1] of tau~(A + B u) |D(u)| at p in the slice, split at the roots of det J.
  double Line(const Slice& sl, double p) const {
    auto lp = Lagrange3(p);
    double D[3];
    for (int iu = 0; iu < 3; ++iu) D[iu] = sl.c[iu][0] * lp[0] + sl.c[iu][1] * lp[1] + sl.c[iu][2] * lp[2];
    double d0 = D[0], d1 = -3.0 * D[0] + 4.0 * D[1] - D[2], d2 = 2.0 * D[0] - 4.0 * D[1] + 2.0 * D[2];
    double A = Lerp(sl.e[0][0], sl.e[0][1], p), A1 = Lerp(sl.e[1][0], sl.e[1][1], p);
    double cuts[4] = {0.0};
    int n = 1 + QuadraticRoots(d0, d1, d2, cuts + 1);
    if (n == 3 && cuts[1] > cuts[2]) std::swap(cuts[1], cuts[2]);
    cuts[n++] = 1.0;
    double sum = 0.0;
    for (int i = 0; i + 1 < n; ++i) sum += range_.Line(A, A1 - A, cuts[i], cuts[i + 1], d0, d1, d2);
    return sum;
  }

  const RangeTau& range_;
  double c_[3][3][3];  // signed det J at (u, p, q) in {0, 1/2, 1}^3; det J is triquadratic
  double f_[2][2][2];  // corner field [u][p][q]
};

// The seams of tau~ inside (lo, hi) (ascending) and the mild kinks' total slope change.
struct Breakpoints {
  std::vector<double> seams;
  double mildKink = 0.0;
};

// A run of mild breakpoints [i0, i1) strictly between two seams (or the range ends) at x0 < x1,
// with tau~'s right limit y0 at x0 and left limit y1 at x1.
struct Run {
  double x0, y0, x1, y1;
  int i0, i1;
  int worst = -1;        // the breakpoint farthest from the cubic fit
  double error = 0.0;    // area between tau~ and the cubic fit
};

// The cross-axis Gauss rules are exact where tau~ is cubic over a piece, so a run's error scales
// with how far tau~ departs from a cubic: the one through the run's ends and thirds.
void FitCubic(const TauCurve& tau, Run& r) {
  double w = r.x1 - r.x0, xs[4] = {r.x0, r.x0 + w / 3.0, r.x0 + 2.0 * w / 3.0, r.x1};
  double ys[4] = {r.y0, tau(xs[1]), tau(xs[2]), r.y1};
  auto cubic = [&](double x) {
    double sum = 0.0;
    for (int a = 0; a < 4; ++a) {
      double l = ys[a];
      for (int b = 0; b < 4; ++b) if (b != a) l *= (x - xs[b]) / (xs[a] - xs[b]);
      sum += l;
    }
    return sum;
  };
  double xPrev = r.x0, dPrev = 0.0, maxDev = 0.0;
  r.error = 0.0;
  for (int i = r.i0; i <= r.i1; ++i) {
    double x = i < r.i1 ? tau.X(i) : r.x1, d = i < r.i1 ? std::fabs(tau.Y(i) - cubic(x)) : 0.0;
    r.error += 0.5 * (d + dPrev) * (x - xPrev);
    if (d > maxDev) { maxDev = d; r.worst = i; }
    xPrev = x;
    dPrev = d;
  }
}

Run MakeRun(const TauCurve& tau, double x0, double y0, double x1, double y1, int i0, int i1) {
  Run r{x0, y0, x1, y1, i0, i1};
  if (i1 > i0) FitCubic(tau, r);
  return r;
}

// Mild kinks promoted to seams where tau~ is farthest from cubic, in order of the runs' error
// (area off the cubic relative to the range's mean tau~ times its width), until every run is below
// kRunTolerance or kMaxPromoted are promoted.
void Promote(const TauCurve& tau, double lo, double hi, double meanTau, std::vector<double>& seams) {
  std::vector<Run> runs;
  std::vector<double> fixed{lo};
  fixed.insert(fixed.end(), seams.begin(), seams.end());
  fixed.push_back(hi);
  for (size_t k = 0; k + 1 < fixed.size(); ++k) {
    double x0 = fixed[k], x1 = fixed[k + 1], below = std::nextafter(x1, -INFINITY);
    int i0 = tau.Piece(x0) + 1, i1 = tau.Piece(below) + 1;  // breakpoints in (x0, x1)
    runs.push_back(MakeRun(tau, x0, tau(x0), x1, tau.Eval(tau.Piece(below), x1), i0, i1));
  }
  auto less = [](const Run& a, const Run& b) { return a.error < b.error; };
  std::make_heap(runs.begin(), runs.end(), less);
  double limit = kRunTolerance * meanTau * (hi - lo);
  for (int n = 0; n < kMaxPromoted && !runs.empty() && runs.front().error > limit; ++n) {
    std::pop_heap(runs.begin(), runs.end(), less);
    Run r = runs.back();
    runs.pop_back();
    double xm = tau.X(r.worst), ym = tau.Y(r.worst);
    seams.push_back(xm);
    runs.push_back(MakeRun(tau, r.x0, r.y0, xm, ym, r.i0, r.worst));
    std::push_heap(runs.begin(), runs.end(), less);
    runs.push_back(MakeRun(tau, xm, ym, r.x1, r.y1, r.worst + 1, r.i1));
    std::push_heap(runs.begin(), runs.end(), less);
  }
  std::sort(seams.begin(), seams.end());
}

// Mean of tau~ over [lo, hi] (trapezoids between breakpoints: exact).
double MeanTau(const TauCurve& tau, double lo, double hi) {
  double sum = 0.0, x = lo, y = tau(lo);
  for (int i = tau.Piece(lo) + 1; i < tau.Size() && tau.X(i) < hi; ++i) {
    double yl = tau.Eval(i - 1, tau.X(i));  // left limit
    sum += 0.5 * (y + yl) * (tau.X(i) - x);
    x = tau.X(i);
    y = tau.Y(i);
  }
  sum += 0.5 * (y + tau.Eval(tau.Piece(std::nextafter(hi, -INFINITY)), hi)) * (hi - x);
  return sum / (hi - lo);
}

Breakpoints Classify(const TauCurve& tau, double lo, double hi, double maxTau) {
  Breakpoints b;
  for (int i = tau.Piece(lo) + 1; i < tau.Size() && tau.X(i) < hi;) {
    int last = i;
    while (last + 1 < tau.Size() && tau.X(last + 1) == tau.X(i)) ++last;
    double step = std::fabs(tau.Y(last) - tau.Y(i)), mL = tau.Slope(i - 1), mR = tau.Slope(last);
    double kink = std::fabs(mR - mL);
    if (step == 0.0 && mL * mR > 0.0 && kink <= kMildKink * std::max(std::fabs(mL), std::fabs(mR))) {
      b.mildKink += kink;
    } else {
      bool apart = b.seams.empty() || tau.X(i) - b.seams.back() > kSeamMerge * (hi - lo);
      if (apart && step + kink * (hi - lo) > kSeamFloor * maxTau) b.seams.push_back(tau.X(i));
    }
    i = last + 1;
  }
  Promote(tau, lo, hi, MeanTau(tau, lo, hi), b.seams);
  return b;
}

// Panels per cross axis so that the mild kinks' error estimate drops below kCrossTolerance.
int CrossPanels(const Breakpoints& b, double range, double maxTau) {
#ifdef PBVR_FORCE_Q
  return PBVR_FORCE_Q;
#endif
  (void)b; (void)range; (void)maxTau;
  return 1;
}

// The line axis: seams matter only where they meet the two faces across it, so the axis whose
// end faces hold the fewest seams in their field ranges; ties go to the most field change.
int LineAxis(const Hex& h, const std::vector<double>& seams) {
  int best = 0;
  double bestCost = INFINITY;
  for (int axis = 0; axis < 3; ++axis) {
    double change = 0.0;
    int count = 0;
    for (int end = 0; end < 2; ++end) {
      double lo = INFINITY, hi = -INFINITY;
      for (int a = 0; a < 2; ++a)
        for (int b = 0; b < 2; ++b) {
          int i[3] = {a, b, b};
          i[axis] = end;
          i[(axis + 1) % 3] = a;
          i[(axis + 2) % 3] = b;
          double f = h.f[i[0]][i[1]][i[2]];
          lo = std::min(lo, f);
          hi = std::max(hi, f);
          if (end == 1) {
            int j[3] = {i[0], i[1], i[2]};
            j[axis] = 0;
            change += std::fabs(f - h.f[j[0]][j[1]][j[2]]);
          }
        }
      for (double P : seams) count += P > lo && P < hi;
    }
    double cost = count - 1e-3 * change / (h.hi - h.lo + 1e-300);  // change / range <= 4
    if (cost < bestCost) { bestCost = cost; best = axis; }
  }
  return best;
}

double IntegrateHex(const TransferFunction& tf, const Hex& h) {
  TauCurve tau(tf.Tables());
  int first = tau.Piece(h.lo) + 1;  // first breakpoint > lo
  bool breakpointInside = first < tau.Size() && tau.X(first) < h.hi;
  if (!breakpointInside) return GaussHex(tau, h);
  double maxTau = tf.MaxTau(h.lo, h.hi);
  if (!(maxTau > 0.0)) return 0.0;
  Breakpoints b = Classify(tau, h.lo, h.hi, maxTau);
  RangeTau range(tau, h.lo, h.hi);
  LineRule rule(range, h, LineAxis(h, b.seams));
  return rule.Integrate(b.seams, CrossPanels(b, h.hi - h.lo, maxTau));
}

}  // namespace

double MeanTauOverTetrahedron(const TransferFunction& tf, double s0, double s1, double s2, double s3) {
  TauCurve tau(tf.Tables());
  double s[4] = {Sane(s0), Sane(s1), Sane(s2), Sane(s3)};
  std::sort(s, s + 4);
  double W = s[3] - s[0];
  if (!(W > 0.0)) return std::max(0.0, tau(s[0]));
  // Density of the field value over the tet (quadratic B-spline, knots s0..s3), piece by piece;
  // the middle piece's mid value comes from the Cox-de Boor form (no cancellation).
  double h1 = s[1] - s[0], h2 = s[2] - s[1], h3 = s[3] - s[2];
  double sum = 0.0, mass = 0.0;
  auto add = [&](const DensityPiece& d) {
    sum += IntegratePiece(tau, d);
    mass += (d.b - d.a) / 6.0 * (d.pa + 4.0 * d.pm + d.pb);
  };
  double p1 = h1 > 0.0 ? 3.0 * h1 / ((s[2] - s[0]) * W) : 0.0;  // p(s1)
  double p2 = h3 > 0.0 ? 3.0 * h3 / ((s[3] - s[1]) * W) : 0.0;  // p(s2)
  if (h1 > 0.0) add({s[0], s[1], 0.0, 0.25 * p1, p1});
  if (h2 > 0.0) {
    double tm = 0.5 * (s[1] + s[2]);
    double pm = 1.5 / W * ((tm - s[0]) / (s[2] - s[0]) + (s[3] - tm) / (s[3] - s[1]));
    add({s[1], s[2], p1, pm, p2});
  }
  if (h3 > 0.0) add({s[2], s[3], p2, 0.25 * p2, 0.0});
  double mean = mass > 0.0 ? sum / mass : tau(s[0]);
  return std::isfinite(mean) ? std::max(0.0, mean) : 0.0;
}

double IntegrateTauOverCell(const TransferFunction& tf, uint8_t kind, const float* v, const float* sv,
                            double cellValue) {
  double result;
  if (kind == PBVR_KIND_TETRA) {
    double volume = device::TetraAbsDetJ(v) / 6.0;
    double mean = sv ? MeanTauOverTetrahedron(tf, sv[0], sv[1], sv[2], sv[3])
                     : std::max(0.0, TauCurve(tf.Tables())(Sane(cellValue)));
    result = volume * mean;
  } else if (kind == PBVR_KIND_HEXAHEDRON || kind == PBVR_KIND_WEDGE) {
    result = IntegrateHex(tf, MakeHex(kind, v, sv, cellValue));
  } else {
    throw std::invalid_argument("IntegrateTauOverCell: unknown cell kind " + std::to_string(kind));
  }
  return std::isfinite(result) ? std::max(0.0, result) : 0.0;
}

}  // namespace pbvr
