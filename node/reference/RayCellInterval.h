// One cell as the reference ray caster sees it: its nodes in double precision, the exact parameter
// intervals where a ray is inside it, and the inverse of its isoparametric map.
//
// Tets (and hexes/wedges/pyramids whose faces are planar and which are convex) are clipped by their
// face planes. Other hexes and wedges are bounded by bilinear patches (the trilinear map restricted
// to a face): the ray's crossings of the faces, plus the points where it touches an edge, split it
// into pieces that are each wholly inside or outside; a piece is inside when its midpoint maps back
// into the reference element. Twisted (non-convex) cells may give several intervals. All tests are
// inclusive by kInsideEps (relative to the cell size) so rays along faces and edges are never lost;
// the integrator takes the union of neighbouring cells' intervals.
#pragma once
#include <array>
#include <cstdint>
#include <vector>

#include "node/mesh/MeshPartition.h"

namespace pbvr {

using Vec3d = std::array<double, 3>;

// x(t) = origin + t dir (dir unit, t = world distance), considered on [tMin, tMax].
struct Ray {
  Vec3d origin, dir;
  double tMin, tMax;
};

struct Interval {
  double t0, t1;
};

// Inclusive slack of inside tests, relative to the cell size (world) or in reference coordinates.
constexpr double kInsideEps = 1e-9;

// A cell's nodes relative to its centre (keeps double precision far from the mesh origin).
struct CellNodes {
  uint8_t kind = kTetra;
  int count = 4;
  Vec3d centre{0, 0, 0};         // relative to the mesh origin
  std::array<Vec3d, 8> x{};      // node positions relative to `centre`
  std::array<double, 8> s{};     // node scalars (cell scalars: the cell value at every node)
  double size = 0;               // bounding-box diagonal
};

CellNodes GatherCell(const MeshPartition& mesh, int64_t cell);

// How a cell's intervals are found. Degenerate (zero-volume) cells have none.
enum class CellShape : uint8_t { kDegenerate, kConvex, kCurved };

CellShape ClassifyCell(const CellNodes& cell);

// Appends the ray's intervals inside the cell (ascending, disjoint; over the whole line, not clipped
// to [tMin, tMax]).
void AppendRayCellIntervals(const CellNodes& cell, CellShape shape, const Ray& ray, std::vector<Interval>& out);

// Isoparametric map X(xi) (relative to cell.centre) and the field at reference coordinates xi.
// Tets: xi = barycentric (r, s, t) of nodes 1..3; wedges: (r, s) triangle, t axis; hexes: [0,1]^3.
Vec3d MapToCell(const CellNodes& cell, const Vec3d& xi);
double FieldAt(const CellNodes& cell, const Vec3d& xi);

// Damped Newton solve of X(xi) = x (x relative to cell.centre) from the start in `xi`; true when
// converged (residual <= 1e-12 size). On failure `xi` holds the best iterate found.
bool InvertMap(const CellNodes& cell, const Vec3d& x, Vec3d& xi);

// xi inside the reference element, inclusive by eps.
bool InsideReference(uint8_t kind, const Vec3d& xi, double eps);

// Reference centre of the element (the Newton start of last resort).
Vec3d ReferenceCentre(uint8_t kind);

}  // namespace pbvr
