#include "mpi/CollectiveErrors.h"

#include <stdexcept>
#include <vector>

namespace pbvr {

int ExitCodeOf(const std::exception& e) {
  if (dynamic_cast<const UsageError*>(&e) || dynamic_cast<const std::invalid_argument*>(&e)) return kExitUsage;
  if (dynamic_cast<const DataError*>(&e)) return kExitData;
  if (dynamic_cast<const DeviceError*>(&e)) return kExitDevice;
  return kExitInternal;
}

void ThrowTyped(int code, const std::string& what, bool everyRank) {
  switch (code) {
    case kExitUsage: throw UsageError(what, everyRank);
    case kExitData: throw DataError(what, everyRank);
    case kExitDevice: throw DeviceError(what, everyRank);
    default: throw InternalError(what, everyRank);
  }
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
    const auto* typed = dynamic_cast<const Error*>(&e);
    if (code == kExitInternal && !(typed && (typed->EveryRank() || dynamic_cast<const InternalError*>(&e))))
      message = "internal: " + message;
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
  ThrowTyped(header[0], text.data(), true);
}

}  // namespace pbvr
