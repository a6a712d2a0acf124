// The work budget: before a frame generates anything, the ranks add up the candidates and the
// particles their plans predict (an allreduce, so every rank decides alike) and each checks the
// memory of the frame's buffers; a frame past the budget is refused on every rank with a UsageError
// that names what to change.
#pragma once
#include <mpi.h>

#include <array>

#include "node/device/ParticleRenderer.h"
#include "pbvr/Settings.hpp"

namespace pbvr {

// The default budget: about a minute of generate+project at kCandidatesPerRankSecond per rank
// (docs/performance.md § Work budget).
constexpr double kCandidatesPerRankSecond = 1e8;
constexpr double kDefaultBudgetSeconds = 60;

// The large buffers a frame allocates on a rank beyond what the session holds (the mesh, its cell
// tables, the compositor's pixel sums: CheckPixelSumMemory).
enum FrameBuffer : int {
  kPlanBuffer,           // the view's work items
  kNearBuffer,           // the refined near-eye cells: mesh, cell tables and work items
  kTileFilterBuffer,     // converged tiles: the items' tile boxes and the kept items
  kZBufferBuffer,        // the z-buffers of the largest batch (those not yet held)
  kImageTileBuffer,      // this rank's averaged image tile (RGBA floats)
  kGatheredImageBuffer,  // rank 0: the gathered fine image and the image at its final size
  kMergedBatchBuffer,    // rank 0 of the reduce compositor: the merged z-buffers of a batch
  kOpacityBuffer,        // render.opacity "rays": the optical-depth sums (per host thread, and the ranks' total)
  kFrameBufferCount
};
using FrameMemory = std::array<double, kFrameBufferCount>;  // bytes per buffer
const char* FrameBufferName(int buffer);

struct FrameWork {
  double candidates = 0;      // predicted over all ranks and passes
  double candidatesPerPass = 0;
  double particles = 0;       // expected over all ranks and passes (ParticleExpectation.h)
  double particlesLo = 0, particlesHi = 0;  // sure bounds on `particles` (hard core: lo 0)
  bool particlesPredicted = false;  // the three above were computed (else 0: RenderSpec::predictParticles)
  double budget = 0;          // the frame's budget in candidates
  double hostBytes = 0;       // the most any rank needs beyond what it holds (the sum of `memory`)
  double availableBytes = 0;  // on that rank (where no rank is short of memory: this rank's)
  FrameMemory memory{};       // that rank's buffers
  int memoryRank = 0;         // that rank
  bool memoryShort = false;   // some rank needs more than it has (the same on every rank)
  uint64_t nearParents = 0, nearChildren = 0, planEntries = 0;  // all ranks
  bool overflow = false;      // a rank's plan or refinement is past its cap
};

// This rank's available memory: MemAvailable of /proc/meminfo (+inf where unknown), or
// $PBVR_MEM_AVAILABLE_MB where set (a test's small machine).
double AvailableBytes();

// The ranks' predictions together (collective). `session`: this rank's bytes of the buffers the
// session allocates for the frame (z-buffers, image tile, gathered image, merged batch); the
// renderer's buffers come from `local`.
FrameWork AgreeOnFrameWork(const WorkPrediction& local, const FrameSettings& frame, const FrameMemory& session,
                           MPI_Comm comm);

// Whether the frame's candidates are past its budget (or a plan past its cap).
bool PastWorkBudget(const FrameWork& work);

// Throws UsageError when the frame is past its budget or memory (the same on every rank: `work`
// is agreed). Its message names the predicted particles where they were predicted.
void CheckWorkBudget(const FrameWork& work, const FrameSettings& frame);

// Bytes of the compositor's pixel sums on a rank (PassAverager: 3 sums, 3 sums of squares, hits
// and stop marks per fine pixel of its tile), and the check before they are allocated: throws
// UsageError naming them when they exceed this rank's available memory.
double PixelSumBytes(double tilePixels);
void CheckPixelSumMemory(double tilePixels, int rank);

}  // namespace pbvr
