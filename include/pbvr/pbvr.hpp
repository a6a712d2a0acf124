// pbvr's C++ API: sort-free particle-based volume rendering of a distributed unstructured mesh,
// collective over an MPI communicator. Each rank hands the renderer its own partition (a view of
// its arrays, or a file to read); rank 0 gets the image.
//
//   pbvr::Renderer renderer(MPI_COMM_WORLD);
//   renderer.SetMesh(view);                    // geometry setup, kept across frames
//   for (each time step) {
//     renderer.UpdateField(view.field);        // new values, same topology
//     pbvr::Frame f = renderer.Render(settings);
//     if (rank == 0) pbvr::WriteImage(f.image, "frame.png");
//   }
//
// Every Renderer method is collective: all ranks of the communicator call it in the same order.
// Errors are the typed exceptions of pbvr/Error.hpp, raised on every rank alike (EveryRank()).
// The library never calls exit() and never prints except where documented (progress, warnings).
#pragma once
#include <array>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include <mpi.h>

#include "pbvr/Error.hpp"
#include "pbvr/Image.hpp"
#include "pbvr/Settings.hpp"

struct _cl_context;
struct _cl_device_id;

namespace pbvr {

// The library's version, "major.minor.patch".
const char* Version();

enum class ValueType : uint8_t { kFloat32, kFloat64 };
enum class IndexType : uint8_t { kInt32, kInt64 };
enum class Association : uint8_t { kPoint, kCell };

// VTK cell type codes (the codes of VTK, Conduit Blueprint's shape_map and OSPRay) that pbvr
// renders, for MeshView::cellTypes. Quadratic cells are split into 8 linear children when the
// mesh is set.
namespace cell {
enum Type : uint8_t {
  kTetra = 10, kVoxel = 11, kHexahedron = 12, kWedge = 13, kPyramid = 14,
  kQuadraticTetra = 24, kQuadraticHexahedron = 25, kTriQuadraticHexahedron = 29,
};
}  // namespace cell

constexpr int kMagnitude = -1;  // FieldView::component: the Euclidean norm of the components

// A field over the mesh: `tuples` tuples of `components` values, interleaved, one per point or
// per cell. Non-owning: the caller's array must stay alive and unchanged during the call it is
// passed to (SetMesh, UpdateField); pbvr keeps no pointer to it afterwards, unless `borrow` is set.
struct FieldView {
  const void* values = nullptr;
  ValueType type = ValueType::kFloat64;
  Association association = Association::kPoint;
  int64_t tuples = 0;      // must equal the mesh's point (cell) count
  int components = 1;
  int component = 0;       // which component, or kMagnitude
  std::string name = "field";  // for messages
  // Zero-copy: a float field of one component whose tuples are the partition's own (linear cells,
  // every point used, no ghost cells) is then read in place, by the kernels too, until the next
  // SetMesh or UpdateField: the caller keeps the array alive and unchanged until then (change the
  // values only through UpdateField). Other fields are copied as without it.
  bool borrow = false;
};

// One rank's partition of the mesh over the caller's arrays (non-owning, see FieldView).
// Cell c has the nodes connectivity[offsets[c] .. offsets[c+1]) in VTK's node order.
struct MeshView {
  const void* points = nullptr;          // x y z per point, interleaved
  ValueType pointType = ValueType::kFloat64;
  int64_t pointCount = 0;
  const void* connectivity = nullptr;    // point indices of all cells
  IndexType connectivityType = IndexType::kInt64;
  int64_t connectivitySize = 0;          // entries in connectivity
  const void* offsets = nullptr;         // cellCount + 1 entries, offsets[0] = 0
  IndexType offsetType = IndexType::kInt64;
  const uint8_t* cellTypes = nullptr;    // cell::Type per cell
  int64_t cellCount = 0;
  // Optional: a global id per cell, unique over all ranks, that keys the random numbers; with
  // them the image does not depend on how the cells are split across ranks. Without them the ids
  // are the cell's index in rank order (rank 0's cells first), so the image depends on the split.
  const uint64_t* globalCellIds = nullptr;
  // Optional: VTK ghost flags per cell; cells with the DUPLICATECELL bit (1) are not rendered.
  const uint8_t* ghostCells = nullptr;
  FieldView field;
  // Optional: the colour from a second array (the scene's "color_field"), point or cell data with
  // its own component; the opacity, hence the particle density, stays a function of `field`. It is
  // copied (never borrowed) and kept by UpdateField, which changes `field` only.
  std::optional<FieldView> colorField;
};

// The OpenCL device. Default: the first GPU of any platform, else the first device
// ($PBVR_OPENCL_PLATFORM, when set, restricts the platforms as `platform` does).
struct DeviceOptions {
  std::string platform;            // the first platform whose name contains this
  // The caller's own context and one of its devices (both or neither); pbvr retains them and
  // makes its own command queue.
  _cl_context* context = nullptr;
  _cl_device_id* device = nullptr;
};

struct RendererOptions {
  DeviceOptions device;
  std::string compositor = "reduce-scatter";  // or "reduce" (MPI_Reduce of whole images to rank 0)
  // Z-buffer memory of one batch of passes in MB, for frames whose render.batch_memory_mb is 0
  // (0 here: RenderSpec::BatchMemoryMB's default).
  double batchMemoryMB = 0;
  bool progress = false;  // rank 0 prints passes done on stderr
  // The first frame, when known ahead: its transfer function is set up and its first batch's
  // z-buffers are made while the mesh is read or set.
  std::optional<FrameSettings> firstFrame;
};

// What a frame cost and did. Seconds are this rank's; counts are summed over the ranks.
struct FrameTimings {
  int passes = 0;                 // rendered (fewer than asked when a target error was reached)
  double estimatedError = 0;      // eq. 17, 0-255, from the per-pixel variance over the passes
  double seconds = 0;             // the whole call on the slowest rank
  std::vector<std::pair<std::string, double>> stages;  // this rank, in pipeline order
  uint64_t particles = 0, candidates = 0, cellVisits = 0;
  // The --timings JSON of the command line (per-stage min/mean/max over ranks, counts), the
  // same text on every rank. The first frame after SetMesh/ReadMesh also lists their stages
  // ("read", "setup"), in `stages` too.
  std::string json;
  bool cancelled = false;  // a progressive frame stopped by its callback (Render with ProgressiveOptions)
};

struct Frame {
  Image image;          // rank 0
  FrameTimings timings;
};

// What the ranks agreed on about the mesh.
struct MeshSummary {
  uint64_t cells = 0;                   // kernel cells over all ranks (quadratic cells count 8)
  std::array<double, 6> bounds{};       // xmin xmax ymin ymax zmin zmax
  std::array<double, 2> fieldRange{};   // of the field over the cells
};

// Where a progressive frame stands after a batch of passes.
struct BatchProgress {
  int passes = 0;             // rendered so far
  int passesAsked = 0;        // the frame's render.passes
  double estimatedError = 0;  // eq. 17 estimate (0-255) of the running average
  double seconds = 0;         // since the frame began, on rank 0
};

// Progressive refinement: after each batch of passes but the last, rank 0's `onBatch` gets the
// running average (the image of the passes so far, as Frame::image) and returns true to go on,
// false to stop the frame there (rank 0 decides; the decision reaches every rank at that batch
// boundary). Other ranks' callbacks are not called. Rank 0 also sizes the batches so that each
// takes about `batchSeconds` (from the passes' measured rate; at most the batch memory), starting
// with `firstBatchPasses`, and each at least as many passes as those before it (every batch visits
// all cells: about log2(passes) visits a frame). Any split of the passes gives the same final image.
struct ProgressiveOptions {
  std::function<bool(const Image& average, const BatchProgress& progress)> onBatch;
  double batchSeconds = 0.075;
  int firstBatchPasses = 2;
};

// The time values of the steps that `path` holds, in time order (at least one): a .pvd
// collection's timesteps, an Exodus file's time values, the numbers of the existing files a
// pattern with one integer conversion names ("out_%04d.pvtu"), or {0} for any other mesh file.
// Reads only the index (collection, Exodus header, directory). Not collective. DataError,
// UsageError for a bad pattern.
std::vector<double> TimeSteps(const std::string& path);

// What Renderer::ReadTimeStep did.
struct StepRead {
  bool fieldOnly = false;  // every rank kept the last step's geometry: only the field was read
  double seconds = 0;      // the read and the mesh or field setup, on the slowest rank
};

class Renderer {
 public:
  // Collective. Starts the OpenCL device (in the background until the mesh is set).
  explicit Renderer(MPI_Comm comm, const RendererOptions& options = {});
  ~Renderer();
  Renderer(Renderer&&) noexcept;
  Renderer& operator=(Renderer&&) noexcept;

  // This rank's partition from the caller's arrays: validated (sizes, point ids, cell types,
  // NaN/Inf) and converted into the kernels' layout (docs/library.md says what is copied).
  // Replaces any earlier mesh. A rank may pass an empty view (no cells) when others have cells.
  void SetMesh(const MeshView& mesh);
  // Reads `path` (.vtu .pvtu .vtk .e .exo .ex2): a .pvtu is split by pieces across the ranks, a
  // single file is read by every rank and cut into ranges of equal estimated work for `balanceFor`.
  void ReadMesh(const std::string& path, const FieldRequest& field, const FrameSettings& balanceFor = {});
  // Reads time step `step` (an index into TimeSteps(path)) of `path`, as ReadMesh reads a file.
  // Where this rank's files of the step have the points and cells of the step read last (same
  // counts and the same stored bytes of points and cells; the same Exodus file), only the field
  // arrays are read and, on every rank alike, only the field's setup is redone (as UpdateField:
  // the partition and its cut across ranks are kept).
  StepRead ReadTimeStep(const std::string& path, size_t step, const FieldRequest& field,
                        const FrameSettings& balanceFor = {});
  // New field values on the same mesh (same layout as the view given to SetMesh, or the same
  // association and counts): only the field's ranges, culling and majorants are redone.
  void UpdateField(const FieldView& field);
  // Does a frame's setup (transfer function, compositor buffers) without rendering, so that the
  // first Render with these settings costs only the frame. Optional. Returns the setup's timings
  // since the mesh was set or read (stages "read", "setup"; no passes), which the next frame's
  // timings then leave out.
  FrameTimings Prepare(const FrameSettings& frame);
  // Renders one frame; the image on rank 0.
  Frame Render(const FrameSettings& frame);
  // The same frame, progressively: see ProgressiveOptions. A stopped frame has the image of the
  // passes done (timings.passes, timings.cancelled).
  Frame Render(const FrameSettings& frame, const ProgressiveOptions& progressive);
  // Counts of the field's values in `bins` equal bins over Mesh().fieldRange, summed over the
  // ranks (each rank counts its partition's values: points shared by partitions count once per
  // rank). Collective.
  std::vector<uint64_t> FieldHistogram(int bins) const;

  MeshSummary Mesh() const;
  std::string DeviceName() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};


}  // namespace pbvr
