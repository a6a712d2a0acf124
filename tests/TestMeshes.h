// Small generated meshes for the tests (built with VTK, written as .vtu and friends).
#pragma once
#include <array>
#include <string>

#include <vtkSmartPointer.h>
#include <vtkUnstructuredGrid.h>

namespace pbvr::test {

// How each cube of a box mesh is split into cells; kMixed: cube (i, j, k) as hex, six tets, two
// wedges or six pyramids by (i + j + k) % 4 (an FEM mesh of mixed kinds).
enum class CubeSplit { kHex, kFiveTets, kSixTets, kTwoWedges, kSixPyramids, kMixed };
// The split's name for test names ("Hex", "FiveTets", ...).
std::string SplitName(CubeSplit s);

struct Box {
  std::array<double, 3> lo{0, 0, 0}, hi{1, 1, 1};
};

// The box divided into nx*ny*nz cubes, each split as `split` (VTK node order, positive volumes).
vtkSmartPointer<vtkUnstructuredGrid> MakeBoxMesh(const Box& box, int nx, int ny, int nz, CubeSplit split);

// Adds (or replaces) point array `name`: value = a + grad . x.
void AddLinearPointField(vtkUnstructuredGrid* grid, const std::string& name, double a,
                         std::array<double, 3> grad);

// Writes by extension: .vtu (appended raw), .vtk (legacy binary), .exo (Exodus II).
void WriteMesh(vtkUnstructuredGrid* grid, const std::string& path);

// Writes `pieces` .vtu pieces (contiguous cell ranges) plus the .pvtu index at `pvtuPath`.
void WritePvtu(vtkUnstructuredGrid* grid, const std::string& pvtuPath, int pieces);

// A fresh empty directory for one test (under /tmp), removed by nobody: cheap and debuggable.
std::string MakeTempDir(const std::string& tag);

}  // namespace pbvr::test
