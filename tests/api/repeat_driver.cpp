// Repeated frames of the C++ API under mpirun: one pbvr::Renderer renders the same frames again and
// again, and each equals the frame of a fresh renderer (no frame before it), byte for byte, with
// the same passes and estimate:
//
//   pbvr_repeat_driver hex|tet
//
// Each rank holds a contiguous range of a generated box of hexahedra (or of six tetrahedra per
// cube), global ids the cell's index in the whole box, so images do not depend on the split. The
// sequence (a frame of fixed passes is one batch here): 160 passes, 160 of another seed, 24 passes
// three times, 160 again, a target error three times, 160, the target again, 24. Before the
// z-buffer fill fix a batch larger than the last fill read fragments older batches had left: the
// sixth frame's batch (the first after a fill of only 24 passes) counted the other seed's
// fragments past the 24 passes as its own (the same epoch tag).
// Prints "repeat: ok" and exits 0, or one line per failure and exits 1.
#include <mpi.h>

#include <cmath>
#include <cstdio>
#include <cstring>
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
  const bool hex = argc > 1 && std::strcmp(argv[1], "hex") == 0;
  {
    Box box = MakeBox(hex ? 8 : 6, hex, 12, rank, size);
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
    pbvr::FrameSettings s;
    s.width = s.height = 48;
    s.camera = pbvr::CameraSpec{{1.3, -1.7, 1.1}, {0, 0, 0}, {0, 0, 1}, 30.0, false, {}};
    s.transferFunction.rgbPoints = {0, 0.2, 0.3, 0.8, 1, 0.9, 0.1, 0.1};
    s.transferFunction.points = {0, 0, 0.5, 0, 1, 0.8, 0.5, 0};
    s.transferFunction.unitDistance = 0.2;
    s.render.seed = 23;
    pbvr::FrameSettings fixed = s, larger = s, other = s, target = s;
    fixed.render.passes = 24;
    larger.render.passes = other.render.passes = 160;
    other.render.seed = 24;
    target.render.passes = 4096;
    target.render.targetError = 3.0;
    // A fresh renderer's frame: no frame before it.
    const pbvr::RendererOptions options;
    const auto fresh = [&](const pbvr::FrameSettings& f) {
      pbvr::Renderer r(MPI_COMM_WORLD, options);
      r.SetMesh(v);
      return r.Render(f);
    };
    const pbvr::Frame refFixed = fresh(fixed), refLarger = fresh(larger), refOther = fresh(other),
                      refTarget = fresh(target);
    Check(refTarget.timings.passes > fixed.render.passes && refTarget.timings.passes < target.render.passes,
          "the target needs more passes than the fixed frame and fewer than the cap (" +
              std::to_string(refTarget.timings.passes) + ")", rank);

    pbvr::Renderer renderer(MPI_COMM_WORLD, options);
    renderer.SetMesh(v);
    const std::vector<std::pair<std::string, const pbvr::FrameSettings*>> frames = {
        {"larger", &larger}, {"other", &other},   {"fixed", &fixed},   {"fixed", &fixed},
        {"fixed", &fixed},   {"larger", &larger}, {"target", &target}, {"target", &target},
        {"target", &target}, {"larger", &larger}, {"target", &target}, {"fixed", &fixed}};
    for (size_t k = 0; k < frames.size(); ++k) {
      const pbvr::Frame f = renderer.Render(*frames[k].second);
      const std::string& kind = frames[k].first;
      const pbvr::Frame& ref = kind == "fixed"    ? refFixed
                               : kind == "larger" ? refLarger
                               : kind == "other"  ? refOther
                                                  : refTarget;
      const std::string what = "frame " + std::to_string(k + 1) + " (" + kind + ", " + (hex ? "hex" : "tet") + ")";
      Check(f.timings.passes == ref.timings.passes,
            what + ": " + std::to_string(f.timings.passes) + " passes, a fresh renderer " +
                std::to_string(ref.timings.passes), rank);
      Check(f.timings.estimatedError == ref.timings.estimatedError,
            what + ": estimate " + std::to_string(f.timings.estimatedError) + ", a fresh renderer's " +
                std::to_string(ref.timings.estimatedError), rank);
      if (rank == 0) Check(f.image.rgba == ref.image.rgba, what + ": image differs from a fresh renderer's", rank);
      if (rank == 0) std::printf("%s: %d passes, estimate %.6f\n", what.c_str(), f.timings.passes, f.timings.estimatedError);
    }
  }
  int all = 0;
  MPI_Allreduce(&failures, &all, 1, MPI_INT, MPI_SUM, MPI_COMM_WORLD);
  if (rank == 0 && all == 0) std::printf("repeat: ok\n");
  MPI_Finalize();
  return all == 0 ? 0 : 1;
}
