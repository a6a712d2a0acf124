// Global cell ids must be unique over all ranks: they key the random numbers, so two cells with one
// id would draw the same particles. Each rank checks its own cells when it converts them
// (node/mesh/CellConversion.cpp); this checks across ranks, where each rank holds other pieces.
#pragma once
#include <mpi.h>

#include "node/mesh/MeshPartition.h"

namespace pbvr {

// Collective. Each id goes to an owner rank (by a hash of it), which looks for repeats; a repeated
// id is a DataError on every rank naming the id and the file (piece) of two cells that carry it.
// Nothing is sent where no rank's ids came from a GlobalCellIds array (file indices are unique).
void CheckGlobalIdsAcrossRanks(const MeshPartition& mesh, MPI_Comm comm);

}  // namespace pbvr
