// `pbvr serve`'s image writing overlapped with the next frame: rank 0 encodes and writes frame n's
// image, then prints its answer line, in a thread while frame n + 1 renders. Answers keep their
// order (one write in flight at a time) and each comes only after its file is in place, so a client
// that waits for an answer before its next request sees the same protocol as before.
#pragma once
#include <exception>
#include <future>
#include <string>

#include <mpi.h>
#include <nlohmann/json.hpp>

#include "pbvr/pbvr.hpp"

namespace pbvr {

class OverlappedWrite {
 public:
  // Rank 0: starts writing `frame`'s image to `output`, then prints `answer` (with "write_seconds",
  // the thread's encode + write) as one line on stdout. Other ranks: nothing. Local; call Join first.
  void Start(Frame frame, std::string output, nlohmann::json answer, int rank);
  // Waits for the write in flight (if any): its error, e.g. an unwritable path, is thrown on every
  // rank. Collective. Returns the seconds this rank waited (0 where nothing was in flight).
  double Join(MPI_Comm comm);
  // Join in two halves, so that a frame's own agreement carries the write's outcome (one collective
  // where no write failed): Wait waits here and keeps the write's error, returning the seconds
  // waited; Failed says whether there was one; Raise (collective, called by every rank once any
  // rank failed) throws it on every rank as Join does.
  double Wait();
  bool Failed() const { return bool(error_); }
  void Raise(MPI_Comm comm);
  ~OverlappedWrite();

 private:
  std::future<void> pending_;
  std::exception_ptr error_;
};

}  // namespace pbvr
