// Reads the time steps of a series (node/mesh/TimeSeries.h) into this rank's partition, keeping
// what it read of the last step's geometry: a step whose pieces have the same points and cells
// (GeometryFingerprint, or the same Exodus file) has only its field arrays read. The partition is
// built from the grids exactly as ReadMesh builds it, so its bytes are those of a full read.
#pragma once
#include <map>
#include <memory>
#include <string>

#include "node/mesh/MeshPartition.h"
#include "node/mesh/TimeSeries.h"
#include "pbvr/Settings.hpp"

namespace pbvr {

class StepReader {
 public:
  StepReader();
  ~StepReader();
  StepReader(StepReader&&) noexcept;
  StepReader& operator=(StepReader&&) noexcept;

  // Rank `rank` of `ranks`'s cells of `step` (all of a single file's cells with `whole`, as
  // ReadMesh). `geometryKept` is set when every grid this rank read had the geometry of the last
  // Read with the same field, rank layout and `whole` (only its arrays were read then). The
  // partition's field (scalars, scalarRange, cellScalars) then has the layout of the last Read's,
  // and its points and cells may be left out: where the step came from one grid, the field is
  // mapped through that Read's FieldMap without converting the cells again.
  MeshPartition Read(const SeriesStep& step, const std::string& label, const FieldRequest& field, int rank,
                     int ranks, bool whole, bool& geometryKept);
  // Drops what was kept (the next Read reads everything).
  void Forget();

 private:
  struct Kept;
  std::unique_ptr<Kept> kept_;
};

// A step's piece files: each .pvtu part's pieces, each .vtu part itself, in part order.
std::vector<std::string> StepPieces(const SeriesStep& step);
// A step read whole by every rank and cut by work (one .vtu, .vtk or Exodus file), not by pieces.
bool IsSingleFileStep(const SeriesStep& step);

}  // namespace pbvr
