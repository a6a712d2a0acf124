// A per-rank number as {min, mean, max} over the ranks (the --timings JSON's per-stage entries).
#pragma once
#include <mpi.h>
#include <nlohmann/json.hpp>

namespace pbvr {

// Collective over `comm`.
nlohmann::json MinMeanMax(double v, MPI_Comm comm);

}  // namespace pbvr
