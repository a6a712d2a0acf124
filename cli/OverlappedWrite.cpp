#include "cli/OverlappedWrite.h"

#include <chrono>
#include <cstdio>
#include <utility>

#include "compositor/ImageWriter.h"
#include "mpi/CollectiveErrors.h"

namespace pbvr {
namespace {

double Now() { return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count(); }

}  // namespace

void OverlappedWrite::Start(Frame frame, std::string output, nlohmann::json answer, int rank) {
  if (rank != 0) return;
  pending_ = std::async(std::launch::async, [frame = std::move(frame), output = std::move(output),
                                             answer = std::move(answer)]() mutable {
    const double t0 = Now();
    WriteImage(frame.image, output);
    answer["write_seconds"] = Now() - t0;
    std::fputs((answer.dump() + "\n").c_str(), stdout);
    std::fflush(stdout);
  });
}

double OverlappedWrite::Join(MPI_Comm comm) {
  const double t0 = Now();
  RunAgreed(comm, [&] {
    if (pending_.valid()) pending_.get();
  });
  return Now() - t0;
}

double OverlappedWrite::Wait() {
  const double t0 = Now();
  try {
    if (pending_.valid()) pending_.get();
  } catch (...) {
    error_ = std::current_exception();
  }
  return Now() - t0;
}

void OverlappedWrite::Raise(MPI_Comm comm) {
  std::exception_ptr error = std::exchange(error_, nullptr);
  RunAgreed(comm, [&] {
    if (error) std::rethrow_exception(error);
  });
}

OverlappedWrite::~OverlappedWrite() {
  try {
    if (pending_.valid()) pending_.get();  // an error here has no rank to tell: the caller is unwinding
  } catch (...) {
  }
}

}  // namespace pbvr
