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
    t.estimatedError = report.estimatedError;
    if (setup) t.stages = setup->stages;
    for (const auto& [name, sec] : report.clock.stages) {
      auto it = std::find_if(t.stages.begin(), t.stages.end(), [&](auto& s) { return s.first == name; });
      if (it == t.stages.end()) t.stages.emplace_back(name, sec); else it->second += sec;
    }
    t.particles = SumOverRanks(report.generate.particles, comm);
    t.candidates = SumOverRanks(report.generate.candidates, comm);
    t.cellVisits = SumOverRanks(report.generate.visits, comm);
    t.json = FrameSummaryJson(session, report, settings, setup);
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

Frame Renderer::Render(const FrameSettings& frame) {
  const double start = StageClock::Now();
  const StageClock setup = impl_->session.TakeSetupClock();
  FrameReport report = impl_->session.RenderFrame(frame);
  Frame f;
  if (report.image) f.image = std::move(*report.image);
  f.timings = impl_->Timings(report, frame, setup.stages.empty() ? nullptr : &setup);
  double seconds = StageClock::Now() - start;
  MPI_Allreduce(MPI_IN_PLACE, &seconds, 1, MPI_DOUBLE, MPI_MAX, impl_->comm);
  f.timings.seconds = seconds;
  return f;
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
