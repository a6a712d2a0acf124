// pbvr::Renderer (include/pbvr/pbvr.hpp): the public API over RenderSession.
#include <algorithm>
#include <cmath>

#include <nlohmann/json.hpp>

#include "mpi/CollectiveErrors.h"
#include "mpi/MeshView.h"
#include "mpi/RenderSession.h"
#include "pbvr/pbvr.hpp"

namespace pbvr {

const char* Version() { return PBVR_VERSION; }

struct Renderer::Impl {
  MPI_Comm comm;
  RenderSession session;
  std::optional<ViewedMesh> viewed;  // how SetMesh's view maps onto the partition (UpdateField)
  std::optional<TimeSeries> series;  // the series ReadTimeStep read last

  static SessionOptions Options(const RendererOptions& o) {
    SessionOptions s;
    s.device.platform = o.device.platform;
    s.device.context = o.device.context;
    s.device.device = o.device.device;
    s.compositor = o.compositor;
    s.batchMemoryMB = o.batchMemoryMB;
    s.progress = o.progress;
    s.firstFrame = o.firstFrame;
    return s;
  }
  Impl(MPI_Comm c, const RendererOptions& o) : comm(c), session(c, Options(o)) {}

  FrameTimings Timings(const FrameReport& report, const FrameSettings& settings, const StageClock* setup) {
    FrameTimings t;
    t.passes = report.passes;
    if (setup) t.stages = setup->stages;
    for (const auto& [name, sec] : report.clock.stages) {
      auto it = std::find_if(t.stages.begin(), t.stages.end(), [&](auto& s) { return s.first == name; });
      if (it == t.stages.end()) t.stages.emplace_back(name, sec); else it->second += sec;
    }
    FrameTotals totals;  // from the summary's own sums: no collectives of their own
    t.json = FrameSummaryJson(session, report, settings, setup, &totals);
    t.particles = totals.particles;
    t.candidates = totals.candidates;
    t.cellVisits = totals.visits;
    t.estimatedError = totals.estimatedError;
    return t;
  }
};

Renderer::Renderer(MPI_Comm comm, const RendererOptions& options) : impl_(std::make_unique<Impl>(comm, options)) {}
Renderer::~Renderer() = default;
Renderer::Renderer(Renderer&&) noexcept = default;
Renderer& Renderer::operator=(Renderer&&) noexcept = default;

void Renderer::SetMesh(const MeshView& view) {
  impl_->viewed.reset();
  ViewedMesh viewed = ConvertMeshView(view, impl_->comm);  // collective: agreed errors
  MeshPartition partition = std::move(viewed.partition);
  viewed.partition = MeshPartition{};
  impl_->session.SetMesh(std::move(partition), "mesh view");
  impl_->viewed = std::move(viewed);
}

void Renderer::ReadMesh(const std::string& path, const FieldRequest& field, const FrameSettings& balanceFor) {
  impl_->viewed.reset();
  impl_->session.ReadMesh(path, field, balanceFor);
}

std::vector<double> TimeSteps(const std::string& path) {
  std::vector<double> times;
  for (const SeriesStep& step : OpenTimeSeries(path).steps) times.push_back(step.time);
  return times;
}

StepRead Renderer::ReadTimeStep(const std::string& path, size_t step, const FieldRequest& field,
                                const FrameSettings& balanceFor) {
  const double start = StageClock::Now();
  impl_->viewed.reset();
  SeriesStep chosen;
  RunAgreed(impl_->comm, [&] {
    // Opened again for another path, or for a step past the end (a series still being written).
    if (!impl_->series || impl_->series->path != path || step >= impl_->series->steps.size()) {
      impl_->series.reset();
      impl_->series = OpenTimeSeries(path);
    }
    const size_t n = impl_->series->steps.size();
    if (step >= n)
      throw UsageError(path + ": time step " + std::to_string(step) + " does not exist (" + std::to_string(n) +
                       " step" + (n == 1 ? "" : "s") + ": 0-" + std::to_string(n - 1) + ")");
    chosen = impl_->series->steps[step];
  });
  const std::string label = impl_->series->steps.size() > 1 ? path + " (step " + std::to_string(step) + ")" : path;
  StepRead read;
  read.fieldOnly = impl_->session.ReadStep(chosen, label, field, balanceFor);
  read.seconds = StageClock::Now() - start;
  MPI_Allreduce(MPI_IN_PLACE, &read.seconds, 1, MPI_DOUBLE, MPI_MAX, impl_->comm);
  return read;
}

void Renderer::UpdateField(const FieldView& field) {
  std::vector<double> scalars;  // in the field's own units
  std::array<double, 2> range{};
  const float* borrowed = nullptr;
  RunAgreed(impl_->comm, [&] {
    if (!impl_->viewed) throw UsageError("update field: the mesh was not set from a view (SetMesh)");
    MapFieldView(*impl_->viewed, field, scalars, range, borrowed);
  });
  impl_->session.SetScalars(std::move(scalars), range, borrowed);
}

FrameTimings Renderer::Prepare(const FrameSettings& frame) {
  impl_->session.Prepare(frame);
  const StageClock setup = impl_->session.TakeSetupClock();
  FrameReport none;
  return impl_->Timings(none, frame, &setup);
}

Frame Renderer::Render(const FrameSettings& frame) { return Render(frame, ProgressiveOptions{}); }

Frame Renderer::Render(const FrameSettings& frame, const ProgressiveOptions& progressive) {
  const double start = StageClock::Now();
  const StageClock setup = impl_->session.TakeSetupClock();
  std::optional<BatchHook> hook;
  if (progressive.onBatch) {
    hook.emplace();
    hook->batchSeconds = progressive.batchSeconds;
    hook->firstBatchPasses = uint32_t(std::max(progressive.firstBatchPasses, 1));
    hook->onBatch = [&](const AveragedImage& average, int passes, double error) {
      const BatchProgress p{passes, frame.render.passes, error, StageClock::Now() - start};
      return progressive.onBatch(average, p);  // AveragedImage is pbvr::Image
    };
  }
  FrameReport report = impl_->session.RenderFrame(frame, hook ? &*hook : nullptr);
  Frame f;
  if (report.image) f.image = std::move(*report.image);
  f.timings = impl_->Timings(report, frame, setup.stages.empty() ? nullptr : &setup);
  double seconds = StageClock::Now() - start;
  MPI_Allreduce(MPI_IN_PLACE, &seconds, 1, MPI_DOUBLE, MPI_MAX, impl_->comm);
  f.timings.seconds = seconds;
  f.timings.cancelled = report.cancelled;
  return f;
}

std::vector<uint64_t> Renderer::FieldHistogram(int bins) const {
  RunAgreed(impl_->comm, [&] {
    if (bins < 1 || bins > (1 << 16)) throw UsageError("histogram: bins must be in [1, 65536]");
  });
  std::vector<uint64_t> counts(size_t(bins), 0);
  const MeshPartition& mesh = impl_->session.Mesh();
  const auto range = impl_->session.ScalarRange();
  const double width = range[1] - range[0];
  const float* values = mesh.Scalars();
  for (size_t i = 0, n = values ? mesh.ScalarCount() : 0; i < n; ++i) {
    if (!std::isfinite(values[i])) continue;
    const double t = width > 0 ? (values[i] - range[0]) / width : 0.0;
    counts[size_t(std::clamp(int(t * bins), 0, bins - 1))]++;
  }
  MPI_Allreduce(MPI_IN_PLACE, counts.data(), bins, MPI_UINT64_T, MPI_SUM, impl_->comm);
  return counts;
}

MeshSummary Renderer::Mesh() const {
  MeshSummary m;
  m.cells = impl_->session.GlobalCells();
  m.bounds = impl_->session.Bounds();
  m.fieldRange = impl_->session.ScalarRange();
  return m;
}

std::string Renderer::DeviceName() const { return impl_->session.DeviceName(); }

}  // namespace pbvr
