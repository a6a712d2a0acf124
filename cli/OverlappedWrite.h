// `pbvr serve`'s image writing overlapped with the next frame: rank 0 encodes and writes frame n's
// image, then prints its answer line, in a thread while frame n + 1 renders. Answers keep their
// order (one write in flight at a time) and each comes only after its file is in place, so a client
// that waits for an answer before its next request sees the same protocol as before.
#pragma once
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
  ~OverlappedWrite();

 private:
  std::future<void> pending_;
};

}  // namespace pbvr
