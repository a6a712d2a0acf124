// A caller's mesh view (include/pbvr/pbvr.hpp) into this rank's partition: the arrays are wrapped
// as a VTK grid without copying, then checked and converted as a file's grid is
// (node/mesh/MeshReader.h, ConvertGrid); the field map it records lets UpdateField redo only the
// field.
#pragma once
#include <array>
#include <vector>

#include <mpi.h>

#include "node/mesh/MeshPartition.h"
#include "node/mesh/MeshReader.h"
#include "pbvr/pbvr.hpp"

namespace pbvr {

struct ViewedMesh {
  MeshPartition partition;
  FieldMap map;            // partition points (cells) -> the view's tuples
  FieldRequest request;    // the component picked
  Association association = Association::kPoint;
  int components = 1;
  int64_t tuples = 0;      // the view's point (cell) count
  bool identity = false;   // the partition's points (cells) are the view's tuples, in order
};

// Checks and converts this rank's view. Collective: an error on any rank is raised on every rank.
// Global ids: the view's, else the cell's index in rank order (an exclusive scan of the counts).
ViewedMesh ConvertMeshView(const MeshView& view, MPI_Comm comm);

// Whether `field` can be read in place (FieldView::borrow) by `mesh`'s partition.
bool Borrowable(const ViewedMesh& mesh, const FieldView& field);

// The partition's scalars and their range from new values of the view's field (same association,
// tuple count and components); `borrowed` is the caller's array where it is read in place (then
// `scalars` stays empty), else null. Local; throws DataError or UsageError.
void MapFieldView(const ViewedMesh& mesh, const FieldView& field, std::vector<double>& scalars,
                  std::array<double, 2>& range, const float*& borrowed);

}  // namespace pbvr
