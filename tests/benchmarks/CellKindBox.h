// The benchmarks' box [-0.5, 0.5]^3 of n^3 cubes as cells of one VTK type, converted as a file's
// cells are (ConvertGrid: pyramids become collapsed hexahedra, quadratic cells linear children), with
// the point field "r" = distance from the centre. Equal geometry and field for every type, so that
// particles per second compare cell types at equal work.
#pragma once
#include <array>
#include <cmath>
#include <vector>

#include <vtkCellType.h>
#include <vtkHexahedron.h>
#include <vtkNew.h>
#include <vtkPointData.h>
#include <vtkPoints.h>
#include <vtkDoubleArray.h>
#include <vtkQuadraticHexahedron.h>
#include <vtkQuadraticTetra.h>
#include <vtkTriQuadraticHexahedron.h>
#include <vtkUnstructuredGrid.h>

#include "node/mesh/MeshReader.h"

namespace pbvr::bench {

using Point = std::array<double, 3>;

// Builds the grid: linear cells share the lattice points; quadratic cells get their own nodes.
class CellKindBoxBuilder {
 public:
  explicit CellKindBoxBuilder(int n) : n_(n) {}

  vtkUnstructuredGrid* Build(int type) {
    for (int k = 0; k < n_; ++k)
      for (int j = 0; j < n_; ++j)
        for (int i = 0; i < n_; ++i) Cube(type, i, j, k);
    grid_->SetPoints(points_);
    vtkNew<vtkDoubleArray> r;
    r->SetName("r");
    r->SetNumberOfTuples(points_->GetNumberOfPoints());
    for (vtkIdType p = 0; p < points_->GetNumberOfPoints(); ++p) {
      double x[3];
      points_->GetPoint(p, x);
      r->SetValue(p, std::sqrt(x[0] * x[0] + x[1] * x[1] + x[2] * x[2]));
    }
    grid_->GetPointData()->AddArray(r);
    return grid_;
  }

 private:
  Point Corner(int i, int j, int k) const {
    return {double(i) / n_ - 0.5, double(j) / n_ - 0.5, double(k) / n_ - 0.5};
  }
  vtkIdType Add(const Point& x) { return points_->InsertNextPoint(x.data()); }
  void Cell(int type, const std::vector<vtkIdType>& ids) {
    grid_->InsertNextCell(type, vtkIdType(ids.size()), ids.data());
  }

  // Corner b of cube (i, j, k) by bits (x = bit 0, y = bit 1, z = bit 2).
  void Cube(int type, int i, int j, int k) {
    std::array<Point, 8> c;
    for (int b = 0; b < 8; ++b) c[b] = Corner(i + (b & 1), j + (b >> 1 & 1), k + (b >> 2 & 1));
    const std::array<int, 8> hexOrder{0, 1, 3, 2, 4, 5, 7, 6};  // VTK hexahedron node order
    std::vector<std::array<Point, 4>> tets;                    // Kuhn split: six monotone paths 0 -> 7
    for (int a : {1, 2, 4})
      for (int b : {1, 2, 4})
        if (a != b) tets.push_back({c[0], c[a], c[a | b], c[7]});
    std::array<Point, 8> hex;
    for (int n = 0; n < 8; ++n) hex[n] = c[hexOrder[n]];
    switch (type) {
      case VTK_TETRA:
        for (const auto& t : tets) Cell(VTK_TETRA, {Add(t[0]), Add(t[1]), Add(t[2]), Add(t[3])});
        return;
      case VTK_HEXAHEDRON: {
        std::vector<vtkIdType> ids;
        for (const Point& x : hex) ids.push_back(Add(x));
        return Cell(VTK_HEXAHEDRON, ids);
      }
      case VTK_WEDGE:  // two prisms along z
        Cell(VTK_WEDGE, {Add(c[0]), Add(c[1]), Add(c[2]), Add(c[4]), Add(c[5]), Add(c[6])});
        Cell(VTK_WEDGE, {Add(c[1]), Add(c[3]), Add(c[2]), Add(c[5]), Add(c[7]), Add(c[6])});
        return;
      case VTK_PYRAMID: {  // one per face, apex at the cube's centre
        const Point apex{(c[0][0] + c[7][0]) / 2, (c[0][1] + c[7][1]) / 2, (c[0][2] + c[7][2]) / 2};
        for (int axis = 0; axis < 3; ++axis) {
          const int u = 1 << ((axis + 1) % 3), v = 1 << ((axis + 2) % 3), w = 1 << axis;
          for (int side : {0, w})
            Cell(VTK_PYRAMID, {Add(c[side]), Add(c[side | u]), Add(c[side | u | v]), Add(c[side | v]), Add(apex)});
        }
        return;
      }
      case VTK_QUADRATIC_TETRA:
        for (const auto& t : tets) {
          vtkNew<vtkQuadraticTetra> q;
          Nodes(VTK_QUADRATIC_TETRA, q->GetParametricCoords(), q->GetNumberOfPoints(), [&](const double* r) {
            Point x;
            for (int d = 0; d < 3; ++d)
              x[d] = t[0][d] + r[0] * (t[1][d] - t[0][d]) + r[1] * (t[2][d] - t[0][d]) + r[2] * (t[3][d] - t[0][d]);
            return x;
          });
        }
        return;
      case VTK_QUADRATIC_HEXAHEDRON:
      case VTK_TRIQUADRATIC_HEXAHEDRON: {
        vtkNew<vtkQuadraticHexahedron> q20;
        vtkNew<vtkTriQuadraticHexahedron> q27;
        vtkCell* q = type == VTK_QUADRATIC_HEXAHEDRON ? static_cast<vtkCell*>(q20) : static_cast<vtkCell*>(q27);
        Nodes(type, q->GetParametricCoords(), q->GetNumberOfPoints(), [&](const double* r) {
          double w[8];
          vtkHexahedron::InterpolationFunctions(r, w);
          Point x{0, 0, 0};
          for (int n = 0; n < 8; ++n)
            for (int d = 0; d < 3; ++d) x[d] += w[n] * hex[n][d];
          return x;
        });
        return;
      }
    }
  }

  template <class Map>
  void Nodes(int type, const double* pcoords, int count, Map map) {
    std::vector<vtkIdType> ids;
    for (int n = 0; n < count; ++n) ids.push_back(Add(map(pcoords + 3 * n)));
    Cell(type, ids);
  }

  int n_;
  vtkNew<vtkPoints> points_;
  vtkNew<vtkUnstructuredGrid> grid_;
};

inline MeshPartition MakeCellKindBox(int n, int vtkType) {
  CellKindBoxBuilder builder(n);
  return ConvertGrid(builder.Build(vtkType), "box", FieldRequest{"r", ""}, 0, false);
}

// The box's n^3 cubes as hexahedra bent by x -> x + c (y z, z x, x y): with c = 1 and n = 20, every
// hexahedron's trilinear terms exceed the opacity's affine tolerance (node/opacity/ProjectedOpacity.cpp),
// as the curved cells of real hexahedral meshes do, so that it is integrated in octants.
inline MeshPartition MakeCurvedHexBox(int n, double c = 1.0) {
  CellKindBoxBuilder builder(n);
  vtkUnstructuredGrid* grid = builder.Build(VTK_HEXAHEDRON);
  vtkPoints* points = grid->GetPoints();
  for (vtkIdType p = 0; p < points->GetNumberOfPoints(); ++p) {
    double x[3];
    points->GetPoint(p, x);
    points->SetPoint(p, x[0] + c * x[1] * x[2], x[1] + c * x[2] * x[0], x[2] + c * x[0] * x[1]);
  }
  return ConvertGrid(grid, "box", FieldRequest{"r", ""}, 0, false);
}

}  // namespace pbvr::bench
