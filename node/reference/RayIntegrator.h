// The emission-absorption integral along one ray over the union of its cell intervals:
//   I = int c(s(t)) tau(s(t)) exp(-int_tMin^t tau) dt,   transmittance = exp(-int tau),
// with tau~ and colour the transfer function's piecewise-linear tables (the model PBVR samples).
//
// Pieces are taken front to back; where intervals of neighbouring cells overlap (rays along shared
// faces and edges, or inclusive slack) only the first cell's counts. Each cell's piece is split where
// s crosses a table breakpoint, so every sub-piece has smooth tau(t), c(t): linear in a tet (s is
// linear), the trilinear/wedge interpolant found by Newton inversion in hexes and wedges. Sub-pieces
// are integrated by adaptive Gauss-Kronrod (G7/K15), the optical depth to each node exact in tets
// (tau linear) and from the degree-14 interpolant of tau in hexes and wedges; a sub-interval is accepted when G7 and K15 agree on both the optical depth and
// each emission channel to 1e-7 relative (1e-14 absolute), else halved (at most 30 levels). A ray stops
// once its optical depth exceeds ln(1e12) (transmittance < 1e-12).
#pragma once
#include <array>
#include <cstdint>
#include <vector>

#include "node/mesh/MeshPartition.h"
#include "node/reference/RayCellInterval.h"
#include "node/model/TransferFunction.h"

namespace pbvr {

using Rgb3 = std::array<double, 3>;

struct RaySegment {
  double t0, t1;
  int64_t cell;
};

struct Radiance {
  std::array<double, 3> emission{0, 0, 0};  // not yet composited over a background
  double transmittance = 1.0;
};

class RayIntegrator {
 public:
  RayIntegrator(const MeshPartition& mesh, const TransferFunction& tf);

  // Sorts `segments` and integrates their union, clipped to [ray.tMin, ray.tMax].
  Radiance Integrate(const Ray& ray, std::vector<RaySegment>& segments) const;

  // Double-precision tau~(s) and colour(s): the tables' piecewise-linear functions.
  double Tau(double s) const;
  std::array<double, 3> Colour(double s) const;

  struct Table {  // breakpoints x (ascending) and values y (stride per point), clamped outside
    std::vector<double> x, y;
    int stride = 1;
  };
  struct Accum;

 private:
  void IntegrateCell(const Ray& ray, int64_t cell, double a, double b, Accum& acc) const;
  void IntegrateTet(const CellNodes& c, const Vec3d& o, const Vec3d& d, double a, double b, Accum& acc) const;
  void IntegrateCurved(const CellNodes& c, const Vec3d& o, const Vec3d& d, double a, double b, Accum& acc) const;
  void IntegrateLinear(double a, double b, double sa, double sb, Accum& acc) const;
  // A colour field (mesh.colorScalars): tau~ from the field, colour from the colour field, both
  // interpolated with the cell's shape functions; split where either crosses its table's breakpoints.
  void IntegrateColourField(const CellNodes& c, int64_t cell, const Vec3d& o, const Vec3d& d, double a, double b,
                            Accum& acc) const;

  const MeshPartition& mesh_;
  Table tau_, colour_;
  std::vector<double> breaks_;  // all breakpoints of both tables, ascending, unique
  NanMode nan_ = NanMode::kError;
  Rgb3 nanColour_{1, 1, 0};
};

}  // namespace pbvr
