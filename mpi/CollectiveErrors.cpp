#include "mpi/CollectiveErrors.h"

#include <vector>

#include "node/Error.h"

namespace pbvr {

int ExitCodeOf(const std::exception& e) {
  if (auto* c = dynamic_cast<const CollectiveFailure*>(&e)) return c->exitCode;
  if (dynamic_cast<const UsageError*>(&e) || dynamic_cast<const std::invalid_argument*>(&e)) return kExitUsage;
  if (dynamic_cast<const DataError*>(&e)) return kExitData;
  if (dynamic_cast<const DeviceError*>(&e)) return kExitDevice;
  return kExitInternal;
}

void RunAgreed(MPI_Comm comm, const std::function<void()>& stage) {
  int rank, code = 0;
  MPI_Comm_rank(comm, &rank);
  std::string message;
  try {
    stage();
  } catch (const std::exception& e) {
    code = ExitCodeOf(e);
    message = e.what();
    if (code == kExitInternal && !dynamic_cast<const CollectiveFailure*>(&e)) message = "internal: " + message;
  }
  int mine[2] = {code != 0 ? 0 : 1, rank}, first[2];
  MPI_Allreduce(mine, first, 1, MPI_2INT, MPI_MINLOC, comm);
  if (first[0] != 0) return;  // nobody failed
  const int root = first[1];
  int header[2] = {code, int(message.size())};
  MPI_Bcast(header, 2, MPI_INT, root, comm);
  std::vector<char> text(size_t(header[1]) + 1, '\0');
  if (rank == root) message.copy(text.data(), message.size());
  MPI_Bcast(text.data(), header[1], MPI_CHAR, root, comm);
  throw CollectiveFailure(header[0], text.data());
}

}  // namespace pbvr
