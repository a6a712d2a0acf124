// Front-to-back integration over the union of a ray's cell intervals; per cell, breakpoint splitting
// and adaptive G7/K15 quadrature with spectrally integrated optical depth.
#include "node/reference/RayIntegrator.h"

#include <algorithm>
#include <cmath>

namespace pbvr {

using Rgb = std::array<double, 3>;

// Optical depth T from tMin and emission E so far: a piece of depth P, emission Ep (relative to its
// own entry) adds exp(-T) Ep.
struct RayIntegrator::Accum {
  double T = 0;
  Rgb E{0, 0, 0};
  void Add(double depth, const Rgb& emission) {
    const double trans = std::exp(-T);
    for (int k = 0; k < 3; ++k) E[k] += trans * emission[k];
    T += depth;
  }
};

namespace {

using Accum = RayIntegrator::Accum;
using Table = RayIntegrator::Table;

constexpr double kRelTol = 1e-7;
constexpr double kAbsTol = 1e-14;
constexpr int kMaxDepth = 30;
constexpr double kOpaqueDepth = 27.631021115928547;  // ln(1e12)
constexpr int kProbes = 4;                           // field probes per hex/wedge piece, for breakpoints

// ---- piecewise-linear tables (node/device/kernels/TransferLookup.h semantics, in double) -------------

Table MakeTable(const std::vector<float>& xs, const std::vector<float>& ys, int stride) {
  return {std::vector<double>(xs.begin(), xs.end()), std::vector<double>(ys.begin(), ys.end()), stride};
}

// -1 below the first point (or a single point), n-1 at/above the last, else i with x[i] <= s < x[i+1].
int Segment(const Table& t, double s) {
  const int n = int(t.x.size());
  if (n == 1 || s <= t.x[0]) return -1;
  if (s >= t.x[n - 1]) return n - 1;
  return int(std::upper_bound(t.x.begin(), t.x.end(), s) - t.x.begin()) - 1;
}

// The segment's linear function at s (extrapolated; constant at the clamped ends).
double ValueIn(const Table& t, int seg, int c, double s) {
  const int n = int(t.x.size());
  if (seg < 0) return t.y[c];
  if (seg >= n - 1) return t.y[t.stride * (n - 1) + c];
  const double h = t.x[seg + 1] - t.x[seg];
  const double w = h > 0 ? (s - t.x[seg]) / h : 0.0;
  const double y0 = t.y[t.stride * seg + c], y1 = t.y[t.stride * (seg + 1) + c];
  return y0 + w * (y1 - y0);
}

Rgb ColourIn(const Table& t, int seg, double s) { return {ValueIn(t, seg, 0, s), ValueIn(t, seg, 1, s), ValueIn(t, seg, 2, s)}; }

// ---- the G7/K15 rule with spectral integration matrices --------------------------------------

struct GaussKronrod {
  double x[15], wk[15], wg[7];
  double WK[15][15];  // int_{-1}^{x_i} p = sum_j WK[i][j] p(x_j) for p of degree <= 14
  double WG[7][7];    // the same on the 7 Gauss nodes (x[1], x[3], ..., x[13]), degree <= 6
};

// W = Q V^-1 with V[i][k] = P_k(x_i), Q[i][k] = int_{-1}^{x_i} P_k (Legendre basis: well conditioned).
template <int M>
void IntegrationMatrix(const double* nodes, double W[M][M]) {
  double V[M][2 * M], Q[M][M];
  for (int i = 0; i < M; ++i) {
    double P[M + 1];
    P[0] = 1;
    P[1] = nodes[i];
    for (int k = 1; k < M; ++k) P[k + 1] = ((2 * k + 1) * nodes[i] * P[k] - k * P[k - 1]) / (k + 1);
    for (int k = 0; k < M; ++k) {
      V[i][k] = P[k];
      V[i][M + k] = i == k ? 1 : 0;
      Q[i][k] = k == 0 ? nodes[i] + 1 : (P[k + 1] - P[k - 1]) / (2 * k + 1);
    }
  }
  for (int col = 0; col < M; ++col) {  // Gauss-Jordan with partial pivoting: V -> [I | V^-1]
    int piv = col;
    for (int r = col + 1; r < M; ++r)
      if (std::fabs(V[r][col]) > std::fabs(V[piv][col])) piv = r;
    for (int k = 0; k < 2 * M; ++k) std::swap(V[col][k], V[piv][k]);
    const double inv = 1.0 / V[col][col];
    for (int k = 0; k < 2 * M; ++k) V[col][k] *= inv;
    for (int r = 0; r < M; ++r) {
      if (r == col) continue;
      const double f = V[r][col];
      for (int k = 0; k < 2 * M; ++k) V[r][k] -= f * V[col][k];
    }
  }
  for (int i = 0; i < M; ++i)
    for (int j = 0; j < M; ++j) {
      double w = 0;
      for (int k = 0; k < M; ++k) w += Q[i][k] * V[k][M + j];
      W[i][j] = w;
    }
}

GaussKronrod MakeGaussKronrod() {
  // QUADPACK's qk15 abscissae (descending from 1) and weights.
  const double xgk[8] = {0.991455371120812639206854697526329, 0.949107912342758524526189684047851,
                         0.864864423359769072789712788640926, 0.741531185599394439863864773280788,
                         0.586087235467691130294144845693013, 0.405845151377397166906606412076961,
                         0.207784955007898467600689403773245, 0.0};
  const double wgk[8] = {0.022935322010529224963732008058970, 0.063092092629978553290700663189204,
                         0.104790010322250183839876322541518, 0.140653259715525918745189590510238,
                         0.169004726639267902826583426598550, 0.190350578064785409913256402421014,
                         0.204432940075298892414161999234649, 0.209482141084727828012999174891714};
  const double wg[4] = {0.129484966168869693270611432679082, 0.279705391489276667901467771423780,
                        0.381830050505118944950369775488975, 0.417959183673469387755102040816327};
  GaussKronrod r;
  for (int i = 0; i < 15; ++i) {
    const int m = i < 8 ? i : 14 - i;
    r.x[i] = i < 8 ? -xgk[m] : xgk[m];
    r.wk[i] = wgk[m];
  }
  for (int g = 0; g < 7; ++g) r.wg[g] = wg[g < 4 ? g : 6 - g];
  double gx[7];
  for (int g = 0; g < 7; ++g) gx[g] = r.x[2 * g + 1];
  IntegrationMatrix<15>(r.x, r.WK);
  IntegrationMatrix<7>(gx, r.WG);
  return r;
}

const GaussKronrod& Rule() {
  static const GaussKronrod rule = MakeGaussKronrod();
  return rule;
}

bool Agree(double k, double g) { return std::fabs(k - g) <= kRelTol * std::max(std::fabs(k), std::fabs(g)) + kAbsTol; }

// Adaptive G7/K15 over [a, b] of the pair (tau, c tau exp(-phi)); `f(t, tau, c)` is called at
// ascending t within one interval.
template <class F>
void Adaptive(F& f, double a, double b, int depth, Accum& acc) {
  if (acc.T > kOpaqueDepth) return;
  const GaussKronrod& R = Rule();
  const double half = 0.5 * (b - a), mid = 0.5 * (a + b);
  double tau[15];
  Rgb c[15];
  for (int i = 0; i < 15; ++i) f(mid + half * R.x[i], tau[i], c[i]);
  double PK = 0, PG = 0;
  Rgb EK{0, 0, 0}, EG{0, 0, 0};
  for (int i = 0; i < 15; ++i) {
    double phi = 0;
    for (int j = 0; j < 15; ++j) phi += R.WK[i][j] * tau[j];
    const double w = R.wk[i] * tau[i] * std::exp(-half * phi);
    for (int k = 0; k < 3; ++k) EK[k] += w * c[i][k];
    PK += R.wk[i] * tau[i];
  }
  for (int g = 0; g < 7; ++g) {
    double phi = 0;
    for (int j = 0; j < 7; ++j) phi += R.WG[g][j] * tau[2 * j + 1];
    const int i = 2 * g + 1;
    const double w = R.wg[g] * tau[i] * std::exp(-half * phi);
    for (int k = 0; k < 3; ++k) EG[k] += w * c[i][k];
    PG += R.wg[g] * tau[i];
  }
  bool ok = Agree(PK, PG);
  for (int k = 0; k < 3; ++k) ok = ok && Agree(EK[k], EG[k]);
  if (ok || depth >= kMaxDepth) {
    acc.Add(half * PK, {half * EK[0], half * EK[1], half * EK[2]});
    return;
  }
  Adaptive(f, a, mid, depth + 1, acc);
  Adaptive(f, mid, b, depth + 1, acc);
}

// Linear tau (ta -> tb) and colour (ca -> cb) over [a, b]: the optical depth is exact (quadratic),
// the emission adaptive G7/K15 sharing the K15 node values.
void AdaptiveLinear(double a, double b, double ta, double tb, const Rgb& ca, const Rgb& cb, int depth, Accum& acc) {
  if (acc.T > kOpaqueDepth) return;
  const GaussKronrod& R = Rule();
  const double half = 0.5 * (b - a);
  double w[15];
  Rgb c[15];
  for (int i = 0; i < 15; ++i) {
    const double u = 0.5 * (1 + R.x[i]);  // fraction of the way from a to b
    const double tau = ta + u * (tb - ta), phi = (b - a) * u * (ta + 0.5 * u * (tb - ta));
    w[i] = tau * std::exp(-phi);
    for (int k = 0; k < 3; ++k) c[i][k] = ca[k] + u * (cb[k] - ca[k]);
  }
  Rgb EK{0, 0, 0}, EG{0, 0, 0};
  for (int i = 0; i < 15; ++i)
    for (int k = 0; k < 3; ++k) EK[k] += R.wk[i] * w[i] * c[i][k];
  for (int g = 0; g < 7; ++g)
    for (int k = 0; k < 3; ++k) EG[k] += R.wg[g] * w[2 * g + 1] * c[2 * g + 1][k];
  bool ok = true;
  for (int k = 0; k < 3; ++k) ok = ok && Agree(EK[k], EG[k]);
  if (ok || depth >= kMaxDepth) {
    acc.Add(half * (ta + tb), {half * EK[0], half * EK[1], half * EK[2]});
    return;
  }
  const double tm = 0.5 * (ta + tb);
  const Rgb cm{0.5 * (ca[0] + cb[0]), 0.5 * (ca[1] + cb[1]), 0.5 * (ca[2] + cb[2])};
  AdaptiveLinear(a, a + half, ta, tm, ca, cm, depth + 1, acc);
  AdaptiveLinear(a + half, b, tm, tb, cm, cb, depth + 1, acc);
}

// Illinois (modified regula falsi) root of g on [t0, t1], g(t0) and g(t1) of opposite signs.
template <class G>
double Root(G& g, double t0, double g0, double t1, double g1, double tol) {
  double t = t0;
  int side = 0;
  for (int it = 0; it < 60 && std::fabs(t1 - t0) > tol; ++it) {
    t = (g0 * t1 - g1 * t0) / (g0 - g1);
    const double gt = g(t);
    if (gt == 0) return t;
    if ((gt > 0) == (g1 > 0)) {
      t1 = t; g1 = gt;
      if (side == -1) g0 *= 0.5;
      side = -1;
    } else {
      t0 = t; g0 = gt;
      if (side == 1) g1 *= 0.5;
      side = 1;
    }
  }
  return std::clamp(t, std::min(t0, t1), std::max(t0, t1));
}

Vec3d ClampToReference(uint8_t kind, Vec3d xi) {
  for (double& v : xi) v = std::clamp(v, 0.0, 1.0);
  if (kind == kWedge && xi[0] + xi[1] > 1) {
    const double k = 1.0 / (xi[0] + xi[1]);
    xi[0] *= k; xi[1] *= k;
  }
  return xi;
}

// The interpolated field along the ray inside a hex or wedge (Newton from the previous point,
// then from the centre; the clamped best iterate if both fail).
struct CurvedField {
  const CellNodes& cell;
  Vec3d o, d;
  Vec3d xi;
  double S(double t) {
    const Vec3d x{o[0] + t * d[0], o[1] + t * d[1], o[2] + t * d[2]};
    if (!InvertMap(cell, x, xi)) {
      Vec3d again = ReferenceCentre(cell.kind);
      if (InvertMap(cell, x, again)) xi = again;
      else if (!InsideReference(cell.kind, xi, kInsideEps)) xi = ClampToReference(cell.kind, xi);
    }
    const double s = FieldAt(cell, xi);
    return std::isfinite(s) ? s : cell.s[0];
  }
};

}  // namespace

RayIntegrator::RayIntegrator(const MeshPartition& mesh, const TransferFunction& tf) : mesh_(mesh) {
  const TransferTables& t = tf.Tables();
  tau_ = MakeTable(t.tauS, t.tauV, 1);
  colour_ = MakeTable(t.colS, t.colRGB, 3);
  breaks_ = tau_.x;
  breaks_.insert(breaks_.end(), colour_.x.begin(), colour_.x.end());
  std::sort(breaks_.begin(), breaks_.end());
  breaks_.erase(std::unique(breaks_.begin(), breaks_.end()), breaks_.end());
  nan_ = tf.Nan();
  nanColour_ = tf.NanColour();
}

double RayIntegrator::Tau(double s) const { return ValueIn(tau_, Segment(tau_, s), 0, s); }
Rgb RayIntegrator::Colour(double s) const { return ColourIn(colour_, Segment(colour_, s), s); }

Radiance RayIntegrator::Integrate(const Ray& ray, std::vector<RaySegment>& segments) const {
  std::sort(segments.begin(), segments.end(), [](const RaySegment& p, const RaySegment& q) {
    return p.t0 != q.t0 ? p.t0 < q.t0 : p.t1 != q.t1 ? p.t1 < q.t1 : p.cell < q.cell;
  });
  Accum acc;
  double covered = ray.tMin;
  for (const RaySegment& seg : segments) {
    const double a = std::max(seg.t0, covered), b = std::min(seg.t1, ray.tMax);
    if (!(b > a)) continue;
    IntegrateCell(ray, seg.cell, a, b, acc);
    covered = b;
    if (acc.T > kOpaqueDepth) break;
  }
  return {acc.E, std::exp(-acc.T)};
}

void RayIntegrator::IntegrateCell(const Ray& ray, int64_t cell, double a, double b, Accum& acc) const {
  const CellNodes c = GatherCell(mesh_, cell);
  for (int i = 0; i < c.count; ++i)
    if (std::isnan(c.s[i])) return;  // "nan": no opacity for NaN: the cells it touches are transparent
  const Vec3d o{ray.origin[0] - c.centre[0], ray.origin[1] - c.centre[1], ray.origin[2] - c.centre[2]};
  if (mesh_.HasColorField()) return IntegrateColourField(c, cell, o, ray.dir, a, b, acc);
  if (mesh_.cellScalars) return IntegrateLinear(a, b, c.s[0], c.s[0], acc);
  if (c.kind == kTetra) return IntegrateTet(c, o, ray.dir, a, b, acc);
  IntegrateCurved(c, o, ray.dir, a, b, acc);
}

// s = s0 + grad . (x - x0), grad = J^-T (s_k - s0) with J = [x1-x0, x2-x0, x3-x0].
void RayIntegrator::IntegrateTet(const CellNodes& c, const Vec3d& o, const Vec3d& d, double a, double b,
                                 Accum& acc) const {
  Vec3d e[3];
  for (int k = 0; k < 3; ++k)
    for (int i = 0; i < 3; ++i) e[k][i] = c.x[k + 1][i] - c.x[0][i];
  auto cross = [](const Vec3d& p, const Vec3d& q) {
    return Vec3d{p[1] * q[2] - p[2] * q[1], p[2] * q[0] - p[0] * q[2], p[0] * q[1] - p[1] * q[0]};
  };
  const Vec3d r[3] = {cross(e[1], e[2]), cross(e[2], e[0]), cross(e[0], e[1])};
  const double det = e[0][0] * r[0][0] + e[0][1] * r[0][1] + e[0][2] * r[0][2];
  Vec3d grad{0, 0, 0};
  for (int k = 0; k < 3; ++k)
    for (int i = 0; i < 3; ++i) grad[i] += (c.s[k + 1] - c.s[0]) * r[k][i] / det;
  auto s = [&](double t) {
    double v = c.s[0];
    for (int i = 0; i < 3; ++i) v += grad[i] * (o[i] + t * d[i] - c.x[0][i]);
    return v;
  };
  const double sa = s(a), sb = s(b);
  if (!std::isfinite(sa) || !std::isfinite(sb)) return IntegrateLinear(a, b, c.s[0], c.s[0], acc);
  IntegrateLinear(a, b, sa, sb, acc);
}

// s linear from sa at t = a to sb at t = b: split at every breakpoint strictly between.
void RayIntegrator::IntegrateLinear(double a, double b, double sa, double sb, Accum& acc) const {
  auto piece = [&](double p, double q, double sp, double sq) {
    const double sm = 0.5 * (sp + sq);
    const int ts = Segment(tau_, sm), cs = Segment(colour_, sm);
    const double tp = ValueIn(tau_, ts, 0, sp), tq = ValueIn(tau_, ts, 0, sq);
    if (tp == 0 && tq == 0) return;  // transparent
    const Rgb cp = ColourIn(colour_, cs, sp), cq = ColourIn(colour_, cs, sq);
    if (tp == tq && cp == cq) {  // constant: closed form
      const double depth = tp * (q - p), opacity = -std::expm1(-depth);
      return acc.Add(depth, {cp[0] * opacity, cp[1] * opacity, cp[2] * opacity});
    }
    AdaptiveLinear(p, q, tp, tq, cp, cq, 0, acc);
  };
  const double lo = std::min(sa, sb), hi = std::max(sa, sb);
  auto first = std::upper_bound(breaks_.begin(), breaks_.end(), lo);
  auto last = std::lower_bound(breaks_.begin(), breaks_.end(), hi);  // breakpoints in (lo, hi)
  if (!(hi > lo) || first >= last) return piece(a, b, sa, sb);
  double p = a, sp = sa;
  const int n = int(last - first);
  for (int k = 0; k < n && acc.T <= kOpaqueDepth; ++k) {
    const double beta = sb > sa ? *(first + k) : *(last - 1 - k);
    const double q = std::clamp(a + (beta - sa) / (sb - sa) * (b - a), p, b);
    piece(p, q, sp, beta);
    p = q;
    sp = beta;
  }
  if (acc.T <= kOpaqueDepth) piece(p, b, sp, sb);
}

// Probes s at kProbes + 1 points, locates each breakpoint crossing between probes (Illinois), then
// integrates the smooth pieces adaptively.
void RayIntegrator::IntegrateCurved(const CellNodes& c, const Vec3d& o, const Vec3d& d, double a, double b,
                                    Accum& acc) const {
  CurvedField field{c, o, d, ReferenceCentre(c.kind)};
  double ts[kProbes + 1], ss[kProbes + 1];
  for (int k = 0; k <= kProbes; ++k) {
    ts[k] = k == kProbes ? b : a + (b - a) * k / kProbes;
    ss[k] = field.S(ts[k]);
  }
  thread_local std::vector<double> cuts;
  cuts.assign(1, a);
  const double tol = 1e-10 * (b - a);  // a kink that close to a cut costs nothing measurable
  for (int k = 0; k < kProbes; ++k) {
    const double lo = std::min(ss[k], ss[k + 1]), hi = std::max(ss[k], ss[k + 1]);
    auto first = std::upper_bound(breaks_.begin(), breaks_.end(), lo);
    auto last = std::lower_bound(breaks_.begin(), breaks_.end(), hi);
    const int n = int(std::max<std::ptrdiff_t>(0, last - first));
    double tl = ts[k];
    for (int j = 0; j < n; ++j) {
      const double beta = ss[k + 1] > ss[k] ? *(first + j) : *(last - 1 - j);
      auto g = [&](double t) { return field.S(t) - beta; };
      const double gl = g(tl), gr = ss[k + 1] - beta;
      if (gl == 0 || (gl > 0) == (gr > 0)) continue;  // not bracketed here (non-monotone s)
      tl = Root(g, tl, gl, ts[k + 1], gr, tol);
      if (tl > cuts.back()) cuts.push_back(tl);
    }
  }
  if (b > cuts.back()) cuts.push_back(b);
  auto sample = [&](double t, double& tau, Rgb& col) {
    const double s = field.S(t);
    tau = Tau(s);
    col = Colour(s);
  };
  for (size_t k = 0; k + 1 < cuts.size(); ++k) {
    field.xi = ReferenceCentre(c.kind);
    field.S(cuts[k]);
    Adaptive(sample, cuts[k], cuts[k + 1], 0, acc);
  }
}

namespace {

// A cell's interpolated node values along the ray t -> o + t d: constant (cell data), linear (tet:
// s0 + grad . (x - x0)) or by inverting the hex/wedge map (CurvedField).
struct FieldAlongRay {
  const CellNodes& cell;
  bool constant;
  Vec3d o, d, grad{0, 0, 0};
  CurvedField curved;
  FieldAlongRay(const CellNodes& c, bool cellData, const Vec3d& o_, const Vec3d& d_)
      : cell(c), constant(cellData), o(o_), d(d_), curved{c, o_, d_, ReferenceCentre(c.kind)} {
    if (constant || c.kind != kTetra) return;
    Vec3d e[3];
    for (int k = 0; k < 3; ++k)
      for (int i = 0; i < 3; ++i) e[k][i] = c.x[k + 1][i] - c.x[0][i];
    auto cross = [](const Vec3d& p, const Vec3d& q) {
      return Vec3d{p[1] * q[2] - p[2] * q[1], p[2] * q[0] - p[0] * q[2], p[0] * q[1] - p[1] * q[0]};
    };
    const Vec3d r[3] = {cross(e[1], e[2]), cross(e[2], e[0]), cross(e[0], e[1])};
    const double det = e[0][0] * r[0][0] + e[0][1] * r[0][1] + e[0][2] * r[0][2];
    for (int k = 0; k < 3; ++k)
      for (int i = 0; i < 3; ++i) grad[i] += (c.s[k + 1] - c.s[0]) * r[k][i] / det;
  }
  double S(double t) {
    if (constant) return cell.s[0];
    if (cell.kind != kTetra) return curved.S(t);
    double v = cell.s[0];
    for (int i = 0; i < 3; ++i) v += grad[i] * (o[i] + t * d[i] - cell.x[0][i]);
    return std::isfinite(v) ? v : cell.s[0];
  }
};

// Appends to `cuts` the t in (a, b) where f crosses one of `breaks` (probed at kProbes + 1 points,
// each bracketed crossing refined by Illinois).
template <class F>
void AddCrossings(F& f, double a, double b, const std::vector<double>& breaks, std::vector<double>& cuts) {
  double ts[kProbes + 1], ss[kProbes + 1];
  for (int k = 0; k <= kProbes; ++k) {
    ts[k] = k == kProbes ? b : a + (b - a) * k / kProbes;
    ss[k] = f(ts[k]);
  }
  const double tol = 1e-10 * (b - a);
  for (int k = 0; k < kProbes; ++k) {
    const double lo = std::min(ss[k], ss[k + 1]), hi = std::max(ss[k], ss[k + 1]);
    auto first = std::upper_bound(breaks.begin(), breaks.end(), lo);
    auto last = std::lower_bound(breaks.begin(), breaks.end(), hi);
    for (auto it = first; it < last; ++it) {
      const double beta = *it;
      auto g = [&](double t) { return f(t) - beta; };
      const double gl = ss[k] - beta, gr = ss[k + 1] - beta;
      if (gl == 0 || (gl > 0) == (gr > 0)) continue;
      cuts.push_back(Root(g, ts[k], gl, ts[k + 1], gr, tol));
    }
  }
}

}  // namespace

void RayIntegrator::IntegrateColourField(const CellNodes& c, int64_t cell, const Vec3d& o, const Vec3d& d, double a,
                                         double b, Accum& acc) const {
  CellNodes cc = c;
  bool nanColour = false;
  const int64_t off = mesh_.offsets[size_t(cell)];
  for (int i = 0; i < c.count; ++i) {
    cc.s[i] = mesh_.colorScalars[size_t(mesh_.colorCellScalars ? cell : mesh_.connectivity[size_t(off + i)])];
    nanColour = nanColour || std::isnan(cc.s[i]);
  }
  // A NaN node makes the interpolated colour NaN in the whole cell: NanColor, or nothing.
  if (nanColour && nan_ != NanMode::kColor) return;
  FieldAlongRay s(c, mesh_.cellScalars, o, d), cs(cc, mesh_.colorCellScalars || nanColour, o, d);
  auto fs = [&](double t) { return s.S(t); };
  auto fc = [&](double t) { return cs.S(t); };
  thread_local std::vector<double> cuts;
  cuts.assign({a, b});
  AddCrossings(fs, a, b, tau_.x, cuts);
  if (!nanColour) AddCrossings(fc, a, b, colour_.x, cuts);
  std::sort(cuts.begin(), cuts.end());
  cuts.erase(std::unique(cuts.begin(), cuts.end()), cuts.end());
  auto sample = [&](double t, double& tau, Rgb& col) {
    tau = Tau(fs(t));
    col = nanColour ? nanColour_ : Colour(fc(t));
  };
  for (size_t k = 0; k + 1 < cuts.size() && acc.T <= kOpaqueDepth; ++k) Adaptive(sample, cuts[k], cuts[k + 1], 0, acc);
}

}  // namespace pbvr
