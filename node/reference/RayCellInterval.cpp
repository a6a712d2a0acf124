// Ray/cell intervals: face-plane clipping for convex cells; face crossings (triangles, bilinear
// patches) plus edge touches, classified by midpoint inversion, for curved hexes and wedges.
#include "node/reference/RayCellInterval.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace pbvr {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kPlanarEps = 1e-10;     // faces flatter than this (relative) count as planes
constexpr double kTouchEps = 1e-7;       // edge nearer than this (relative) splits the ray there
constexpr double kDegenerateEps = 1e-10; // |det J| <= this * size^3 everywhere: zero volume

Vec3d Add(const Vec3d& a, const Vec3d& b) { return {a[0] + b[0], a[1] + b[1], a[2] + b[2]}; }
Vec3d Sub(const Vec3d& a, const Vec3d& b) { return {a[0] - b[0], a[1] - b[1], a[2] - b[2]}; }
Vec3d Scale(const Vec3d& a, double k) { return {a[0] * k, a[1] * k, a[2] * k}; }
Vec3d Madd(const Vec3d& a, const Vec3d& b, double k) { return {a[0] + k * b[0], a[1] + k * b[1], a[2] + k * b[2]}; }
double Dot(const Vec3d& a, const Vec3d& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
Vec3d Cross(const Vec3d& a, const Vec3d& b) {
  return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}
double Norm(const Vec3d& a) { return std::sqrt(Dot(a, a)); }
double Det(const Vec3d& a, const Vec3d& b, const Vec3d& c) { return Dot(a, Cross(b, c)); }

// ---- reference elements ----------------------------------------------------------------------

// Shape functions N and derivatives dN[node][k] (VTK node order, as node/device/kernels/CellShape.h).
void Shape(uint8_t kind, const Vec3d& xi, double N[8], double dN[8][3]) {
  const double r = xi[0], s = xi[1], t = xi[2];
  if (kind == kTetra) {
    N[0] = 1 - r - s - t; N[1] = r; N[2] = s; N[3] = t;
    const double d[4][3] = {{-1, -1, -1}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
    for (int i = 0; i < 4; ++i) for (int k = 0; k < 3; ++k) dN[i][k] = d[i][k];
    return;
  }
  if (kind == kWedge) {
    const double w = 1 - r - s, tm = 1 - t;
    const double n[6] = {w * tm, r * tm, s * tm, w * t, r * t, s * t};
    const double d[6][3] = {{-tm, -tm, -w}, {tm, 0, -r}, {0, tm, -s}, {-t, -t, w}, {t, 0, r}, {0, t, s}};
    for (int i = 0; i < 6; ++i) { N[i] = n[i]; for (int k = 0; k < 3; ++k) dN[i][k] = d[i][k]; }
    return;
  }
  const double rm = 1 - r, sm = 1 - s, tm = 1 - t;
  const double n[8] = {rm * sm * tm, r * sm * tm, r * s * tm, rm * s * tm, rm * sm * t, r * sm * t, r * s * t, rm * s * t};
  const double d[8][3] = {{-sm * tm, -rm * tm, -rm * sm}, {sm * tm, -r * tm, -r * sm}, {s * tm, r * tm, -r * s},
                          {-s * tm, rm * tm, -rm * s},    {-sm * t, -rm * t, rm * sm}, {sm * t, -r * t, r * sm},
                          {s * t, r * t, r * s},          {-s * t, rm * t, rm * s}};
  for (int i = 0; i < 8; ++i) { N[i] = n[i]; for (int k = 0; k < 3; ++k) dN[i][k] = d[i][k]; }
}

// X(xi) and the Jacobian's columns dX/dxi_k.
void MapAndJacobian(const CellNodes& c, const Vec3d& xi, Vec3d& X, Vec3d J[3]) {
  double N[8], dN[8][3];
  Shape(c.kind, xi, N, dN);
  X = {0, 0, 0};
  J[0] = J[1] = J[2] = {0, 0, 0};
  for (int i = 0; i < c.count; ++i)
    for (int a = 0; a < 3; ++a) {
      X[a] += N[i] * c.x[i][a];
      for (int k = 0; k < 3; ++k) J[k][a] += dN[i][k] * c.x[i][a];
    }
}

// Solves [J0 J1 J2] d = f; Levenberg-Marquardt regularised where J is (nearly) singular.
Vec3d Solve(const Vec3d J[3], const Vec3d& f) {
  const double det = Det(J[0], J[1], J[2]);
  const double scale = Dot(J[0], J[0]) + Dot(J[1], J[1]) + Dot(J[2], J[2]);
  if (std::fabs(det) > 1e-12 * scale * std::sqrt(scale)) {
    const double inv = 1.0 / det;
    return {Det(f, J[1], J[2]) * inv, Det(J[0], f, J[2]) * inv, Det(J[0], J[1], f) * inv};
  }
  double A[3][4];
  const double mu = 1e-8 * scale + 1e-300;
  for (int i = 0; i < 3; ++i) {
    for (int k = 0; k < 3; ++k) A[i][k] = Dot(J[i], J[k]) + (i == k ? mu : 0.0);
    A[i][3] = Dot(J[i], f);
  }
  const Vec3d c0{A[0][0], A[1][0], A[2][0]}, c1{A[0][1], A[1][1], A[2][1]}, c2{A[0][2], A[1][2], A[2][2]},
      rhs{A[0][3], A[1][3], A[2][3]};
  const double inv = 1.0 / Det(c0, c1, c2);
  return {Det(rhs, c1, c2) * inv, Det(c0, rhs, c2) * inv, Det(c0, c1, rhs) * inv};
}

// ---- faces and edges ---------------------------------------------------------------------------

struct FaceList {
  int count;
  int size[6];
  int node[6][4];
};
constexpr FaceList kWedgeFaces{5, {3, 3, 4, 4, 4}, {{0, 1, 2}, {3, 5, 4}, {0, 3, 4, 1}, {1, 4, 5, 2}, {2, 5, 3, 0}}};
constexpr FaceList kHexFaces{
    6, {4, 4, 4, 4, 4, 4}, {{0, 4, 7, 3}, {1, 2, 6, 5}, {0, 1, 5, 4}, {3, 7, 6, 2}, {0, 3, 2, 1}, {4, 5, 6, 7}}};

const FaceList& Faces(uint8_t kind) { return kind == kWedge ? kWedgeFaces : kHexFaces; }  // hexes, wedges

constexpr int kWedgeEdges[9][2] = {{0, 1}, {1, 2}, {2, 0}, {3, 4}, {4, 5}, {5, 3}, {0, 3}, {1, 4}, {2, 5}};
constexpr int kHexEdges[12][2] = {{0, 1}, {1, 2}, {2, 3}, {3, 0}, {4, 5}, {5, 6},
                                  {6, 7}, {7, 4}, {0, 4}, {1, 5}, {2, 6}, {3, 7}};

// A face loop with repeated (collapsed) nodes removed: pyramid sides become triangles.
struct Polygon {
  int count = 0;
  Vec3d v[4];
};

Polygon FacePolygon(const CellNodes& c, const FaceList& f, int face) {
  Polygon p;
  for (int k = 0; k < f.size[face]; ++k) {
    const Vec3d& x = c.x[f.node[face][k]];
    bool repeat = false;
    for (int j = 0; j < p.count; ++j) repeat = repeat || x == p.v[j];
    if (!repeat) p.v[p.count++] = x;
  }
  return p;
}

// Face plane n . x = n . p with n unit and pointing away from the cell centre (the local origin).
struct Plane {
  Vec3d n, p;
  bool valid;
};

Plane FacePlane(const Polygon& poly) {
  Vec3d n{0, 0, 0}, p{0, 0, 0};
  for (int k = 0; k < poly.count; ++k) {
    n = Add(n, Cross(poly.v[k], poly.v[(k + 1) % poly.count]));  // Newell
    p = Add(p, poly.v[k]);
  }
  p = Scale(p, 1.0 / poly.count);
  const double len = Norm(n);
  if (!(len > 0)) return {n, p, false};
  n = Scale(n, 1.0 / len);
  if (Dot(n, p) < 0) n = Scale(n, -1.0);
  return {n, p, true};
}

// ---- convex cells: clipping by the face planes ------------------------------------------------

// Tets: barycentric lambda_k(o + t d) = alpha_k + t beta_k >= -kInsideEps for all four k.
void ClipTet(const CellNodes& c, const Vec3d& o, const Vec3d& d, std::vector<Interval>& out) {
  double t0 = -kInf, t1 = kInf;
  for (int k = 0; k < 4; ++k) {
    const Vec3d& a = c.x[(k + 1) & 3];
    const Vec3d n = Cross(Sub(c.x[(k + 2) & 3], a), Sub(c.x[(k + 3) & 3], a));
    const double h = Dot(n, Sub(c.x[k], a));  // lambda_k = n . (x - a) / h
    const double alpha = Dot(n, Sub(o, a)) / h, beta = Dot(n, d) / h;
    if (beta == 0.0) {
      if (alpha < -kInsideEps) return;
      continue;
    }
    const double t = (-kInsideEps - alpha) / beta;
    if (beta > 0) t0 = std::max(t0, t); else t1 = std::min(t1, t);
  }
  if (t0 < t1) out.push_back({t0, t1});
}

// Hexes, wedges, pyramids with planar faces: n . (x - p) <= slack for every face plane.
void ClipByFacePlanes(const CellNodes& c, const Vec3d& o, const Vec3d& d, std::vector<Interval>& out) {
  const FaceList& faces = Faces(c.kind);
  const double slack = kInsideEps * c.size;
  double t0 = -kInf, t1 = kInf;
  for (int f = 0; f < faces.count; ++f) {
    const Polygon poly = FacePolygon(c, faces, f);
    if (poly.count < 3) continue;  // collapsed (pyramid apex)
    const Plane pl = FacePlane(poly);
    if (!pl.valid) continue;
    const double dist = Dot(pl.n, Sub(o, pl.p)), rate = Dot(pl.n, d);
    if (rate == 0.0) {
      if (dist > slack) return;
      continue;
    }
    const double t = (slack - dist) / rate;
    if (rate > 0) t1 = std::min(t1, t); else t0 = std::max(t0, t);
  }
  if (t0 < t1) out.push_back({t0, t1});
}

// ---- curved cells: boundary crossings ----------------------------------------------------------

// Möller-Trumbore, inclusive; a ray in the triangle's plane is left to the edge touches.
void CrossTriangle(const Polygon& tri, const Vec3d& o, const Vec3d& d, std::vector<double>& ts) {
  const Vec3d e1 = Sub(tri.v[1], tri.v[0]), e2 = Sub(tri.v[2], tri.v[0]);
  const Vec3d pv = Cross(d, e2);
  const double det = Dot(e1, pv);
  if (!(std::fabs(det) > 1e-14 * Norm(e1) * Norm(e2))) return;
  const double inv = 1.0 / det;
  const Vec3d w = Sub(o, tri.v[0]);
  const double u = Dot(w, pv) * inv;
  const Vec3d qv = Cross(w, e1);
  const double v = Dot(d, qv) * inv;
  if (u < -kInsideEps || v < -kInsideEps || u + v > 1 + kInsideEps) return;
  ts.push_back(Dot(e2, qv) * inv);
}

// Two unit vectors spanning the plane perpendicular to d.
void PerpendicularBasis(const Vec3d& d, Vec3d& e1, Vec3d& e2) {
  const Vec3d helper = std::fabs(d[0]) < 0.6 ? Vec3d{1, 0, 0} : std::fabs(d[1]) < 0.6 ? Vec3d{0, 1, 0} : Vec3d{0, 0, 1};
  e1 = Cross(d, helper);
  e1 = Scale(e1, 1.0 / Norm(e1));
  e2 = Cross(d, e1);
}

// Roots of a u^2 + b u + c in [lo, hi] (stable form; a tangent's slightly negative discriminant
// counts as zero).
int QuadraticRoots(double a, double b, double c, double lo, double hi, double roots[2]) {
  double disc = b * b - 4 * a * c;
  if (disc < 0) {
    if (disc < -1e-12 * (b * b + std::fabs(4 * a * c))) return 0;
    disc = 0;
  }
  const double q = -0.5 * (b + std::copysign(std::sqrt(disc), b));
  double cand[2] = {a != 0 ? q / a : kInf, q != 0 ? c / q : kInf};
  int n = 0;
  for (double u : cand)
    if (u >= lo && u <= hi) roots[n++] = u;
  return n;
}

// Ray / bilinear patch P(u,v) = v0 (1-u)(1-v) + v1 u (1-v) + v2 u v + v3 (1-u) v. Projected on two
// planes containing the ray, P - o = 0 is two bilinear equations; eliminating v leaves a quadratic
// in u. A ray lying in the patch (a ruling, or the plane of a flat patch) is left to the edges.
void CrossBilinear(const Polygon& q, const Vec3d& o, const Vec3d& d, double size, std::vector<double>& ts) {
  Vec3d e[2];
  PerpendicularBasis(d, e[0], e[1]);
  const Vec3d A = Sub(q.v[0], o), B = Sub(q.v[1], q.v[0]), C = Sub(q.v[3], q.v[0]),
              D = Add(Sub(q.v[0], q.v[1]), Sub(q.v[2], q.v[3]));
  double a[2], b[2], c[2], dd[2];
  for (int i = 0; i < 2; ++i) { a[i] = Dot(e[i], A); b[i] = Dot(e[i], B); c[i] = Dot(e[i], C); dd[i] = Dot(e[i], D); }
  const double qa = b[0] * dd[1] - b[1] * dd[0];
  const double qb = a[0] * dd[1] + b[0] * c[1] - a[1] * dd[0] - b[1] * c[0];
  const double qc = a[0] * c[1] - a[1] * c[0];
  if (std::max({std::fabs(qa), std::fabs(qb), std::fabs(qc)}) <= 1e-14 * size * size) return;
  double us[2];
  const int n = QuadraticRoots(qa, qb, qc, -kInsideEps, 1 + kInsideEps, us);
  for (int k = 0; k < n; ++k) {
    const double u = us[k];
    const double den0 = c[0] + dd[0] * u, den1 = c[1] + dd[1] * u;
    const int i = std::fabs(den0) >= std::fabs(den1) ? 0 : 1;
    const double den = i == 0 ? den0 : den1;
    if (!(std::fabs(den) > 1e-14 * size)) continue;  // ruling parallel to the ray
    const double v = -(a[i] + b[i] * u) / den;
    if (v < -kInsideEps || v > 1 + kInsideEps) continue;
    const Vec3d P = Add(Add(q.v[0], Scale(B, u)), Add(Scale(C, v), Scale(D, u * v)));
    ts.push_back(Dot(Sub(P, o), d));
  }
}

// The ray parameter nearest to segment [a, b] when the ray passes within kTouchEps of it (both ends
// when the ray runs along it).
void TouchEdge(const Vec3d& a, const Vec3d& b, const Vec3d& o, const Vec3d& d, double size, std::vector<double>& ts) {
  const Vec3d e = Sub(b, a), w = Sub(o, a);
  const double ee = Dot(e, e), de = Dot(d, e), dw = Dot(d, w), ew = Dot(e, w);
  if (!(ee > 0)) return;
  const double near = kTouchEps * size;
  const double denom = ee - de * de;
  if (denom <= 1e-14 * ee) {  // parallel
    const Vec3d off = Madd(w, d, -dw);
    if (Norm(off) <= near) { ts.push_back(-dw); ts.push_back(Dot(Sub(b, o), d)); }
    return;
  }
  const double s = std::clamp((ew - dw * de) / denom, 0.0, 1.0);
  const double t = s * de - dw;
  if (Norm(Sub(Madd(w, d, t), Scale(e, s))) <= near) ts.push_back(t);
}

// Newton from several starts: a twisted cell may have preimages outside as well as inside.
bool PointInside(const CellNodes& c, const Vec3d& x) {
  Vec3d xi = ReferenceCentre(c.kind);
  if (InvertMap(c, x, xi) && InsideReference(c.kind, xi, kInsideEps)) return true;
  const int corners = c.kind == kWedge ? 6 : 8;
  for (int k = 0; k < corners; ++k) {
    xi = c.kind == kWedge ? Vec3d{k % 3 == 1 ? 0.8 : 0.1, k % 3 == 2 ? 0.8 : 0.1, k < 3 ? 0.1 : 0.9}
                          : Vec3d{k & 1 ? 0.9 : 0.1, k & 2 ? 0.9 : 0.1, k & 4 ? 0.9 : 0.1};
    if (InvertMap(c, x, xi) && InsideReference(c.kind, xi, kInsideEps)) return true;
  }
  return false;
}

void CurvedIntervals(const CellNodes& c, const Vec3d& o, const Vec3d& d, std::vector<Interval>& out) {
  thread_local std::vector<double> ts;
  ts.clear();
  const FaceList& faces = Faces(c.kind);
  for (int f = 0; f < faces.count; ++f) {
    const Polygon poly = FacePolygon(c, faces, f);
    if (poly.count == 3) CrossTriangle(poly, o, d, ts);
    else if (poly.count == 4) CrossBilinear(poly, o, d, c.size, ts);
  }
  const int nEdges = c.kind == kWedge ? 9 : 12;
  for (int k = 0; k < nEdges; ++k) {
    const int* e = c.kind == kWedge ? kWedgeEdges[k] : kHexEdges[k];
    TouchEdge(c.x[e[0]], c.x[e[1]], o, d, c.size, ts);
  }
  std::sort(ts.begin(), ts.end());
  const size_t first = out.size();
  for (size_t k = 0; k + 1 < ts.size(); ++k) {
    const double t0 = ts[k], t1 = ts[k + 1];
    if (!(t1 - t0 > 1e-12 * c.size)) continue;
    if (!PointInside(c, Madd(o, d, 0.5 * (t0 + t1)))) continue;
    if (out.size() > first && out.back().t1 >= t0) out.back().t1 = t1;
    else out.push_back({t0, t1});
  }
}

double MaxAbsDetJ(const CellNodes& c) {
  const int n = c.kind == kWedge ? 6 : 8;
  double m = 0;
  for (int k = 0; k <= n; ++k) {
    Vec3d xi = ReferenceCentre(c.kind);
    if (k < n)
      xi = c.kind == kWedge ? Vec3d{k % 3 == 1 ? 1.0 : 0.0, k % 3 == 2 ? 1.0 : 0.0, k < 3 ? 0.0 : 1.0}
                            : Vec3d{double(k & 1), double((k >> 1) & 1), double((k >> 2) & 1)};
    Vec3d X, J[3];
    MapAndJacobian(c, xi, X, J);
    m = std::max(m, std::fabs(Det(J[0], J[1], J[2])));
  }
  return m;
}

// Planar faces and every node on the inner side of every face plane.
bool ConvexWithPlanarFaces(const CellNodes& c) {
  const FaceList& faces = Faces(c.kind);
  const double tol = kPlanarEps * c.size;
  for (int f = 0; f < faces.count; ++f) {
    const Polygon poly = FacePolygon(c, faces, f);
    if (poly.count < 3) continue;
    const Plane pl = FacePlane(poly);
    if (!pl.valid || Dot(pl.n, pl.p) <= tol) return false;
    for (int k = 0; k < poly.count; ++k)
      if (std::fabs(Dot(pl.n, Sub(poly.v[k], pl.p))) > tol) return false;
    for (int k = 0; k < c.count; ++k)
      if (Dot(pl.n, Sub(c.x[k], pl.p)) > tol) return false;
  }
  return true;
}

}  // namespace

CellNodes GatherCell(const MeshPartition& mesh, int64_t cell) {
  CellNodes c;
  c.kind = mesh.kinds[cell];
  c.count = NodesOf(c.kind);
  const int64_t off = mesh.offsets[cell];
  Vec3d lo{kInf, kInf, kInf}, hi{-kInf, -kInf, -kInf};
  for (int i = 0; i < c.count; ++i) {
    const int64_t id = mesh.connectivity[off + i];
    for (int a = 0; a < 3; ++a) {
      c.x[i][a] = mesh.points[3 * id + a];
      lo[a] = std::min(lo[a], c.x[i][a]);
      hi[a] = std::max(hi[a], c.x[i][a]);
    }
    c.s[i] = mesh.Scalars()[mesh.cellScalars ? cell : id];
  }
  for (int i = 0; i < c.count; ++i) c.centre = Add(c.centre, c.x[i]);
  c.centre = Scale(c.centre, 1.0 / c.count);
  for (int i = 0; i < c.count; ++i) c.x[i] = Sub(c.x[i], c.centre);
  c.size = Norm(Sub(hi, lo));
  return c;
}

CellShape ClassifyCell(const CellNodes& c) {
  if (!(c.size > 0) || !std::isfinite(c.size)) return CellShape::kDegenerate;
  if (MaxAbsDetJ(c) <= kDegenerateEps * c.size * c.size * c.size) return CellShape::kDegenerate;
  if (c.kind == kTetra || ConvexWithPlanarFaces(c)) return CellShape::kConvex;
  return CellShape::kCurved;
}

void AppendRayCellIntervals(const CellNodes& c, CellShape shape, const Ray& ray, std::vector<Interval>& out) {
  if (shape == CellShape::kDegenerate) return;
  const Vec3d o = Sub(ray.origin, c.centre);
  if (c.kind == kTetra) ClipTet(c, o, ray.dir, out);
  else if (shape == CellShape::kConvex) ClipByFacePlanes(c, o, ray.dir, out);
  else CurvedIntervals(c, o, ray.dir, out);
}

Vec3d MapToCell(const CellNodes& c, const Vec3d& xi) {
  Vec3d X, J[3];
  MapAndJacobian(c, xi, X, J);
  return X;
}

double FieldAt(const CellNodes& c, const Vec3d& xi) {
  double N[8], dN[8][3];
  Shape(c.kind, xi, N, dN);
  double f = 0;
  for (int i = 0; i < c.count; ++i) f += N[i] * c.s[i];
  return f;
}

bool InvertMap(const CellNodes& c, const Vec3d& x, Vec3d& xi) {
  const double tol = 1e-12 * c.size;
  Vec3d X, J[3];
  MapAndJacobian(c, xi, X, J);
  Vec3d F = Sub(X, x);
  double r = Norm(F);
  for (int it = 0; it < 60 && r > tol; ++it) {
    const Vec3d step = Solve(J, Scale(F, -1.0));
    double lambda = 1.0, rTry = kInf;
    Vec3d xiTry, XTry, JTry[3];
    for (int k = 0; k < 12; ++k, lambda *= 0.5) {
      xiTry = Madd(xi, step, lambda);
      MapAndJacobian(c, xiTry, XTry, JTry);
      rTry = Norm(Sub(XTry, x));
      if (rTry < r) break;
    }
    if (!(rTry < r)) break;  // no descent: stuck (singular or off the element's image)
    xi = xiTry;
    F = Sub(XTry, x);
    r = rTry;
    J[0] = JTry[0]; J[1] = JTry[1]; J[2] = JTry[2];
  }
  return r <= tol;
}

bool InsideReference(uint8_t kind, const Vec3d& xi, double eps) {
  const double r = xi[0], s = xi[1], t = xi[2];
  if (kind == kTetra) return r >= -eps && s >= -eps && t >= -eps && r + s + t <= 1 + eps;
  if (kind == kWedge) return r >= -eps && s >= -eps && r + s <= 1 + eps && t >= -eps && t <= 1 + eps;
  return r >= -eps && r <= 1 + eps && s >= -eps && s <= 1 + eps && t >= -eps && t <= 1 + eps;
}

Vec3d ReferenceCentre(uint8_t kind) {
  if (kind == kTetra) return {0.25, 0.25, 0.25};
  if (kind == kWedge) return {1.0 / 3, 1.0 / 3, 0.5};
  return {0.5, 0.5, 0.5};
}

}  // namespace pbvr
