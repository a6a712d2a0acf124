// Progressive frames of the C++ API (Renderer::Render with ProgressiveOptions) under mpirun:
//
//   pbvr_progressive_driver [PASSES]
//
// Each rank holds a slab of a generated box of tetrahedra (global ids: the cell's index in the
// whole box, so images do not depend on the split). Checks, on every rank alike:
//  1. a progressive frame's final image equals Render(settings)'s, byte for byte (the passes'
//     sums are exact integers, so any split into batches must give the same image);
//  2. rank 0's callback sees strictly growing pass counts, each batch at least the passes before
//     it, every running average equal to a plain frame of that many passes (same seed);
//  3. a callback that stops at the second batch boundary ends the frame there on every rank:
//     `cancelled`, and the image of exactly the passes done (equal to a plain frame of them);
//  4. a plain frame after those is the fresh renderer's (growing batches once read z-buffer memory
//     the last fill had not emptied).
// Every reference is a plain frame of a fresh renderer.
// Prints "progressive: ok" and exits 0, or one line per failure and exits 1.
#include <mpi.h>

#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include <pbvr/pbvr.hpp>

#include "BoxMesh.h"

using box_mesh::Box;
using box_mesh::Check;
using box_mesh::MakeBox;
using box_mesh::failures;

int main(int argc, char** argv) {
  MPI_Init(&argc, &argv);
  int rank, size;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  MPI_Comm_size(MPI_COMM_WORLD, &size);
  const int passes = argc > 1 ? std::atoi(argv[1]) : 40;
  {
    Box box = MakeBox(10, false, 30, rank, size);
    pbvr::MeshView v;
    v.points = box.xyz.data();
    v.pointCount = int64_t(box.xyz.size() / 3);
    v.connectivity = box.conn.data();
    v.connectivitySize = int64_t(box.conn.size());
    v.offsets = box.offsets.data();
    v.cellTypes = box.types.data();
    v.cellCount = int64_t(box.types.size());
    v.globalCellIds = box.ids.data();
    v.field.values = box.field.data();
    v.field.tuples = v.pointCount;
    pbvr::Renderer renderer(MPI_COMM_WORLD);
    renderer.SetMesh(v);
    pbvr::FrameSettings s;
    s.width = s.height = 64;
    s.camera = pbvr::CameraSpec{{1.3, -1.7, 1.1}, {0, 0, 0}, {0, 0, 1}, 30.0, false, {}};
    s.transferFunction.rgbPoints = {0, 0.2, 0.3, 0.8, 1, 0.9, 0.1, 0.1};
    s.transferFunction.points = {0, 0, 0.5, 0, 1, 0.8, 0.5, 0};
    s.transferFunction.unitDistance = 0.1;
    s.render.passes = passes;
    s.render.seed = 11;
    // A plain frame of p passes from a fresh renderer: no frame before it.
    const auto plain = [&](int p) {
      pbvr::FrameSettings t = s;
      t.render.passes = p;
      pbvr::Renderer fresh(MPI_COMM_WORLD);
      fresh.SetMesh(v);
      return fresh.Render(t).image.rgba;
    };
    const std::vector<float> whole = plain(passes);

    // 1 and 2: never stops.
    std::vector<int> seen;
    std::vector<std::vector<float>> averages;
    pbvr::ProgressiveOptions go;
    go.batchSeconds = 0;  // as small as the growth allows
    go.firstBatchPasses = 1;
    go.onBatch = [&](const pbvr::Image& average, const pbvr::BatchProgress& p) {
      seen.push_back(p.passes);
      averages.push_back(average.rgba);
      return true;
    };
    const pbvr::Frame f = renderer.Render(s, go);
    Check(!f.timings.cancelled && f.timings.passes == passes, "the uncancelled frame has all its passes", rank);
    if (rank == 0) {
      Check(f.image.rgba == whole, "progressive final image == Render()'s", rank);
      Check(seen.size() >= 2, "the callback ran between batches (" + std::to_string(seen.size()) + " times)", rank);
      for (size_t i = 0; i < seen.size(); ++i) {
        const int before = i ? seen[i - 1] : 0;
        Check(seen[i] > before && seen[i] < passes, "pass counts grow and stay below the frame's", rank);
        if (i > 0) Check(seen[i] - before >= before, "each batch has at least the passes before it", rank);
      }
    } else {
      Check(seen.empty(), "the callback runs on rank 0 only", rank);
    }
    int count = int(seen.size());
    MPI_Bcast(&count, 1, MPI_INT, 0, MPI_COMM_WORLD);
    std::vector<int> counts(seen.begin(), seen.end());
    counts.resize(size_t(count));
    MPI_Bcast(counts.data(), count, MPI_INT, 0, MPI_COMM_WORLD);
    for (int i = 0; i < count; ++i) {
      const std::vector<float> ref = plain(counts[size_t(i)]);  // collective
      if (rank == 0) Check(averages[size_t(i)] == ref, "running average " + std::to_string(i) + " == a plain frame of its passes", rank);
    }

    // 3: stop at the second boundary.
    int calls = 0, stoppedAt = 0;
    pbvr::ProgressiveOptions stop = go;
    stop.onBatch = [&](const pbvr::Image&, const pbvr::BatchProgress& p) {
      stoppedAt = p.passes;
      return ++calls < 2;
    };
    const pbvr::Frame g = renderer.Render(s, stop);
    MPI_Bcast(&stoppedAt, 1, MPI_INT, 0, MPI_COMM_WORLD);
    Check(g.timings.cancelled, "the stopped frame says cancelled", rank);
    Check(g.timings.passes == stoppedAt && stoppedAt > 0 && stoppedAt < passes,
          "the stopped frame has the passes of its last batch boundary (" + std::to_string(g.timings.passes) + " vs " +
              std::to_string(stoppedAt) + ")", rank);
    const std::vector<float> ref = plain(stoppedAt);
    if (rank == 0) Check(g.image.rgba == ref, "the stopped frame's image == a plain frame of its passes", rank);

    // 4: after frames of other pass counts (batches of 1, 1, 2, 4, ... passes), the renderer's
    // plain frame is still the fresh renderer's: z-buffer reuse leaves nothing behind.
    const pbvr::Frame h = renderer.Render(s);
    if (rank == 0) Check(h.image.rgba == whole, "a plain frame after progressive ones == a fresh renderer's", rank);
  }
  int all = 0;
  MPI_Allreduce(&failures, &all, 1, MPI_INT, MPI_SUM, MPI_COMM_WORLD);
  if (rank == 0 && all == 0) std::printf("progressive: ok\n");
  MPI_Finalize();
  return all == 0 ? 0 : 1;
}
