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

namespace {

int failures = 0;
void Check(bool ok, const std::string& what, int rank) {
  if (ok) return;
  ++failures;
  std::fprintf(stderr, "rank %d: FAIL: %s\n", rank, what.c_str());
}

struct Box {
  std::vector<double> xyz, field;
  std::vector<int64_t> conn, offsets{0};
  std::vector<uint8_t> types;
  std::vector<uint64_t> ids;
};

// n^3 cubes over [-0.5, 0.5]^3, each a hexahedron or six tetrahedra; this rank's cells are a
// contiguous range of them.
Box MakeBox(int n, bool hex, int rank, int size) {
  Box b;
  const auto idx = [n](int i, int j, int k) { return int64_t((k * (n + 1) + j) * (n + 1) + i); };
  for (int k = 0; k <= n; ++k)
    for (int j = 0; j <= n; ++j)
      for (int i = 0; i <= n; ++i) {
        const double x = double(i) / n - 0.5, y = double(j) / n - 0.5, z = double(k) / n - 0.5;
        b.xyz.insert(b.xyz.end(), {x, y, z});
        b.field.push_back(std::exp(-12 * ((x - 0.15) * (x - 0.15) + y * y + z * z)));
      }
  const int per = hex ? 1 : 6;
  const int64_t cells = int64_t(per) * n * n * n, first = cells * rank / size, last = cells * (rank + 1) / size;
  int64_t c = 0;
  const auto add = [&](const int64_t* nodes, int count, uint8_t type) {
    if (c >= first && c < last) {
      b.conn.insert(b.conn.end(), nodes, nodes + count);
      b.offsets.push_back(int64_t(b.conn.size()));
      b.types.push_back(type);
      b.ids.push_back(uint64_t(c));
    }
    ++c;
  };
  for (int k = 0; k < n; ++k)
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i) {
        const int64_t a = idx(i, j, k), bb = idx(i + 1, j, k), cc = idx(i + 1, j + 1, k), d = idx(i, j + 1, k);
        const int64_t e = idx(i, j, k + 1), f = idx(i + 1, j, k + 1), g = idx(i + 1, j + 1, k + 1), h = idx(i, j + 1, k + 1);
        if (hex) {
          const int64_t nodes[8] = {a, bb, cc, d, e, f, g, h};
          add(nodes, 8, pbvr::cell::kHexahedron);
          continue;
        }
        const int64_t tets[6][4] = {{a, bb, cc, g}, {a, cc, d, g}, {a, d, h, g}, {a, h, e, g}, {a, e, f, g}, {a, f, bb, g}};
        for (const auto& t : tets) add(t, 4, pbvr::cell::kTetra);
      }
  return b;
}

}  // namespace

int main(int argc, char** argv) {
  MPI_Init(&argc, &argv);
  int rank, size;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  MPI_Comm_size(MPI_COMM_WORLD, &size);
  const bool hex = argc > 1 && std::strcmp(argv[1], "hex") == 0;
  {
    Box box = MakeBox(hex ? 8 : 6, hex, rank, size);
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
