#include "compositor/VarianceOverRanks.h"

namespace pbvr {

double EstimatedErrorOverRanks(const VarianceTerms& local, PassAverager* averager, size_t pixels, MPI_Comm comm) {
  double parts[4] = {local.known, local.unpooled, local.squares, local.freedom};
  MPI_Allreduce(MPI_IN_PLACE, parts, 4, MPI_DOUBLE, MPI_SUM, comm);
  const VarianceTerms total{parts[0], parts[1], parts[2], parts[3]};
  if (averager) averager->SetPool(total.Pool());
  return ErrorOfVarianceSum(total.Total(), pixels);
}

}  // namespace pbvr
