#include "mpi/WorkBudget.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <limits>
#include <string>

#include "pbvr/Error.hpp"

namespace pbvr {
namespace {

std::string Sci(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.3g", v);
  return b;
}

std::string Mb(double bytes) { return Sci(bytes / 1048576.0) + " MB"; }

}  // namespace

const char* FrameBufferName(int buffer) {
  static const char* const kNames[kFrameBufferCount] = {
      "the view's work plan", "the refined near-eye cells", "the converged-tile filter",
      "the z-buffers of a batch", "the averaged image tile", "the gathered image (rank 0)",
      "the merged batch of the reduce compositor (rank 0)", "the optical-depth images (render.opacity \"rays\")"};
  return buffer >= 0 && buffer < kFrameBufferCount ? kNames[buffer] : "?";
}

double AvailableBytes() {
  if (const char* fake = std::getenv("PBVR_MEM_AVAILABLE_MB"); fake && *fake) {
    char* end = nullptr;
    const double mb = std::strtod(fake, &end);
    if (end != fake && *end == '\0' && mb >= 0) return mb * 1048576.0;
  }
  std::ifstream in("/proc/meminfo");
  std::string key;
  double kb;
  std::string unit;
  while (in >> key >> kb >> unit)
    if (key == "MemAvailable:") return kb * 1024.0;
  return std::numeric_limits<double>::infinity();
}

FrameWork AgreeOnFrameWork(const WorkPrediction& local, const FrameSettings& frame, const FrameMemory& session,
                           MPI_Comm comm) {
  int size, rank;
  MPI_Comm_size(comm, &size);
  MPI_Comm_rank(comm, &rank);
  FrameWork w;
  // One sum (the predictions and the ranks whose plan overflowed) and one MAXLOC (the rank short
  // of memory by the most); that rank's buffers are broadcast only where some rank is short.
  double sums[8] = {local.candidatesPerPass, double(local.nearParents), double(local.nearChildren),
                    double(local.planEntries), local.particlesPerPass, local.particlesLo, local.particlesHi,
                    local.overflow ? 1.0 : 0.0};
  MPI_Allreduce(MPI_IN_PLACE, sums, 8, MPI_DOUBLE, MPI_SUM, comm);
  FrameMemory memory = session;
  memory[kPlanBuffer] = local.hostBytes - local.nearBytes;
  memory[kNearBuffer] = local.nearBytes;
  memory[kTileFilterBuffer] = local.tileFilterBytes;
  double need = 0;
  for (double b : memory) need += b;
  const double available = AvailableBytes();
  struct {
    double shortfall;
    int rank;
  } worst{need - available, rank};
  if (std::isnan(worst.shortfall)) worst.shortfall = -std::numeric_limits<double>::infinity();
  MPI_Allreduce(MPI_IN_PLACE, &worst, 1, MPI_DOUBLE_INT, MPI_MAXLOC, comm);
  double theirs[kFrameBufferCount + 2];
  std::copy(memory.begin(), memory.end(), theirs);
  theirs[kFrameBufferCount] = need;
  theirs[kFrameBufferCount + 1] = available;
  w.memoryShort = worst.shortfall > 0;
  if (w.memoryShort) MPI_Bcast(theirs, kFrameBufferCount + 2, MPI_DOUBLE, worst.rank, comm);
  const double passes = double(std::max(frame.render.passes, 1));
  w.candidatesPerPass = sums[0];
  w.candidates = sums[0] * passes;
  w.nearParents = uint64_t(sums[1]);
  w.nearChildren = uint64_t(sums[2]);
  w.planEntries = uint64_t(sums[3]);
  w.particles = sums[4] * passes;
  w.particlesLo = sums[5] * passes;
  w.particlesHi = sums[6] * passes;
  w.particlesPredicted = local.particlesPredicted;  // from the frame's spec: alike on every rank
  std::copy(theirs, theirs + kFrameBufferCount, w.memory.begin());
  w.hostBytes = theirs[kFrameBufferCount];
  w.availableBytes = theirs[kFrameBufferCount + 1];
  w.memoryRank = w.memoryShort ? worst.rank : rank;
  w.overflow = sums[7] > 0;
  w.budget = frame.render.workBudget > 0 ? frame.render.workBudget
                                         : kDefaultBudgetSeconds * kCandidatesPerRankSecond * size;
  return w;
}

bool PastWorkBudget(const FrameWork& w) { return w.overflow || !(w.candidates <= w.budget); }

void CheckWorkBudget(const FrameWork& w, const FrameSettings& frame) {
  const std::string change =
      "fewer render.passes, a smaller image, the camera farther from the cells, or a larger "
      "transfer_function.unit_distance";
  if (PastWorkBudget(w)) {
    // Candidates far above particles: the bounds are loose (cells near the eye bounded at their
    // nearest depth, or tau~ far below its maximum over most of a cell), not the image's needs.
    const bool loose = w.particlesPredicted && w.candidates > 10 * w.particles;
    throw UsageError(
        "work budget: the frame would draw about " + Sci(w.candidates) + " particle candidates (" +
        Sci(w.candidatesPerPass) + " per pass x " + std::to_string(frame.render.passes) + " passes)" +
        (w.particlesPredicted ? " for about " + Sci(w.particles) + " particles (at most " + Sci(w.particlesHi) + ")" +
                                    (loose ? ": the thinning bound is loose here (cells near or around the eye, "
                                             "bounded at their nearest depth), so moving the camera away from the "
                                             "cells helps most"
                                           : ": the particles themselves are past it")
                              : std::string()) +
        "; that is more than the budget of " + Sci(w.budget) + " candidates" +
        (w.overflow ? " (the view's plan is past its cap)" : "") + ": choose " + change +
        ", or raise render.work_budget / --work-budget");
  }
  if (w.memoryShort) {
    const int largest = int(std::max_element(w.memory.begin(), w.memory.end()) - w.memory.begin());
    std::string parts;
    for (int b = 0; b < kFrameBufferCount; ++b)
      if (w.memory[b] > 0) parts += std::string(parts.empty() ? "" : ", ") + FrameBufferName(b) + " " + Mb(w.memory[b]);
    const std::string fix =
        largest == kZBufferBuffer || largest == kMergedBatchBuffer
            ? "fewer passes per batch (render.batch_memory_mb) or a smaller image"
            : largest == kPlanBuffer || largest == kNearBuffer || largest == kTileFilterBuffer
                  ? "the camera farther from the cells, or more ranks"
                  : largest == kOpacityBuffer ? "a smaller image or render.opacity \"passes\""
                                              : "a smaller image or a lower render.subpixel_level";
    throw UsageError("work budget: the frame needs about " + Mb(w.hostBytes) + " on rank " +
                     std::to_string(w.memoryRank) + " beyond its mesh, where " + Mb(w.availableBytes) +
                     " are available; the largest is " + FrameBufferName(largest) + " (" + parts + "): choose " + fix);
  }
}

double PixelSumBytes(double tilePixels) {
  return tilePixels * (6 * sizeof(uint64_t) + 2 * sizeof(uint32_t));
}

void CheckPixelSumMemory(double tilePixels, int rank) {
  const double need = PixelSumBytes(tilePixels), available = AvailableBytes();
  if (!(need <= available))
    throw UsageError("work budget: the compositor's pixel sums need about " + Mb(need) + " on rank " +
                     std::to_string(rank) + ", where " + Mb(available) +
                     " are available: choose a smaller image or a lower render.subpixel_level, or more ranks "
                     "(the reduce-scatter compositor splits them)");
}

}  // namespace pbvr
