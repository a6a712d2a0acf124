// One rank's piece of the mesh as plain structs of arrays, ready for the kernels.
#pragma once
#include <array>
#include <cstdint>
#include <map>
#include <string>
#include <utility>
#include <vector>

namespace pbvr {

// Kernel cell kinds. A pyramid is stored as a hexahedron whose top four nodes are the apex
// (VTK's pyramid shape functions are exactly those of such a collapsed hex).
// Orientation is free: kernels use |det J| (a valid VTK wedge has det J < 0 in its shape functions).
enum CellKind : uint8_t { kTetra = 0, kHexahedron = 1, kWedge = 2 };

constexpr int NodesOf(uint8_t kind) { return kind == kTetra ? 4 : kind == kWedge ? 6 : 8; }

struct MeshPartition {
  std::array<double, 3> origin{0, 0, 0};   // points are stored relative to this (partition centre)
  double scale = 1.0;                      // ... and in this unit (node/model/LocalUnits.h)
  std::vector<float> points;               // 3 floats per point, (world - origin) / scale
  std::vector<double> worldPoints;         // the same in world coordinates (kept for SetOrigin)
  std::vector<int64_t> offsets{0};         // nCells + 1, into connectivity
  std::vector<int32_t> connectivity;       // VTK node order per kind
  std::vector<uint8_t> kinds;              // CellKind per cell
  std::vector<uint64_t> globalCellIds;     // per cell, independent of rank layout (RNG key)
  std::vector<float> scalars;              // the requested field: per point, or per cell, normalised:
                                           // (value - fieldFrame[0]) / fieldFrame[1] (LocalUnits.h)
  std::vector<double> fieldValues;         // the same in the field's own units (empty: borrowed)
  std::array<double, 2> fieldFrame{0, 1};  // lo and width of the normalisation of `scalars`
  // When set, the field's values are the caller's own array (a borrowed mesh-view field, read in
  // place: zero-copy) and `scalars` is empty; where the field's normalisation is not the identity,
  // `scalars` holds the normalised copy instead.
  const float* borrowedScalars = nullptr;
  bool cellScalars = false;                // true: scalars are cell data (constant per cell)
  // The colour field (FieldRequest::colorName), per point or per cell like its own array says; empty:
  // the colour follows `scalars`. NaN values only where the transfer function's "nan" allows them.
  std::vector<float> colorScalars;
  bool colorField = false;                 // colorScalars hold the colour (on every rank alike)
  bool colorCellScalars = false;
  std::array<double, 2> colorScalarRange{0, 0};    // of the colour field over used (non-NaN) values
  std::array<double, 6> bounds{0, 0, 0, 0, 0, 0};  // world xmin,xmax,ymin,ymax,zmin,zmax
  std::array<double, 2> scalarRange{0, 0};         // of the requested field over used values
  std::map<std::string, int64_t> skippedCellTypes; // VTK cell type name -> count skipped
  // Where the cells came from, for messages about repeated global ids: (first cell, "PATH: piece 3: ").
  std::vector<std::pair<int64_t, std::string>> idSources;
  bool idsGiven = false;                   // some ids came from a GlobalCellIds array (they may repeat)

  int64_t CellCount() const { return static_cast<int64_t>(kinds.size()); }
  int64_t PointCount() const { return static_cast<int64_t>(points.size() / 3); }
  const float* Scalars() const { return borrowedScalars && scalars.empty() ? borrowedScalars : scalars.data(); }
  size_t ScalarCount() const { return size_t(cellScalars ? CellCount() : PointCount()); }
  bool HasColorField() const { return colorField; }
  // Cell c's node coordinates (x y z per node) into v[24]; returns the node count.
  int CellPoints(int64_t c, float v[24]) const {
    const int n = NodesOf(kinds[size_t(c)]);
    const int64_t o = offsets[size_t(c)];
    for (int p = 0; p < n; ++p)
      for (int k = 0; k < 3; ++k) v[3 * p + k] = points[3 * size_t(connectivity[size_t(o + p)]) + k];
    return n;
  }
};

}  // namespace pbvr
