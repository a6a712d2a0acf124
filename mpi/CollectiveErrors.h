// Errors that end a collective call on every rank: a stage runs on all ranks, then the ranks agree
// on the first failure (lowest rank), so every rank raises the same typed error (EveryRank()).
#pragma once
#include <exception>
#include <functional>
#include <string>

#include <mpi.h>

#include "pbvr/Error.hpp"

namespace pbvr {

// Exit code of an exception: UsageError (or std::invalid_argument) 2, DataError 3, DeviceError 4,
// anything else 1.
int ExitCodeOf(const std::exception& e);

// The typed error (pbvr/Error.hpp) of an exit code.
[[noreturn]] void ThrowTyped(int code, const std::string& what, bool everyRank);

// Runs `stage` on every rank; if it throws on any rank, every rank throws the typed error of the
// lowest failing rank (its kind and message), marked EveryRank(). Collective over `comm`.
void RunAgreed(MPI_Comm comm, const std::function<void()>& stage);

}  // namespace pbvr
