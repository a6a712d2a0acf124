// Compositor::EstimatedError's collective: the ranks' VarianceTerms (compositor/VarianceTerms.h)
// summed in one MPI_Allreduce of 4 doubles, so that the estimate, and the pool of covered-pass
// variance that render.opacity "rays" gives the pixels without one of their own, are the whole
// image's on every rank, whatever the number of ranks.
#pragma once
#include <cstddef>

#include <mpi.h>

#include "compositor/PassAverager.h"
#include "compositor/VarianceTerms.h"

namespace pbvr {

// Collective. `averager` (this rank's, or null where it averages no pixels) takes the summed pool
// for its tiles' variances (PassAverager::SetPool). Returns eq. 17's expected error (0-255).
double EstimatedErrorOverRanks(const VarianceTerms& local, PassAverager* averager, size_t pixels, MPI_Comm comm);

}  // namespace pbvr
