// Errors that end every rank: a stage runs on all ranks, then the ranks agree on the first failure
// (lowest rank), so every rank exits with its code and rank 0 prints its one-line message once.
#pragma once
#include <functional>
#include <stdexcept>
#include <string>

#include <mpi.h>

namespace pbvr {

struct CollectiveFailure : std::runtime_error {
  CollectiveFailure(int code, const std::string& what) : std::runtime_error(what), exitCode(code) {}
  int exitCode;
};

// Exit code of an exception (UsageError 2, DataError 3, DeviceError 4, else 1) and its message.
int ExitCodeOf(const std::exception& e);

// Runs `stage` on every rank; if it throws on any rank, throws CollectiveFailure on all ranks
// carrying the code and message of the lowest failing rank. Collective over `comm`.
void RunAgreed(MPI_Comm comm, const std::function<void()>& stage);

}  // namespace pbvr
