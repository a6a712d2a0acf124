// `pbvr render` of a sequence: the time steps of a series (.pvd, Exodus, file pattern; scene key
// "time" or --time), a camera path or orbit, or both, through the library (pbvr::Renderer:
// ReadTimeStep, Render), one image per frame (a printf pattern, or the frames of an .mp4 that
// ffmpeg then encodes), --timings one record per frame. Collective over the communicator.
#pragma once
#include <string>

#include <mpi.h>

#include "cli/RenderJob.h"
#include "node/scene/Scene.h"

namespace pbvr {

struct SeriesOptions {
  std::string timeFlag;        // --time SPEC (overrides the scene's "time"); "" when not given
  double fps = 24;             // --fps: frames per second of an .mp4
  bool rangeOverTime = false;  // --range-over-time: the transfer function's range over all steps
};

// True when `scene` and `output` make a sequence (SeriesJob) rather than one frame of one file:
// a "time" key or --time, a camera path, a .pvd or file-pattern mesh, an image pattern or an
// .mp4 output, or --range-over-time.
bool IsSequence(const Scene& scene, const RenderOptions& render, const SeriesOptions& series);

void RunSeries(const Scene& scene, const RenderOptions& render, const SeriesOptions& series, MPI_Comm comm);

// Warns (rank 0, once) when the scene's mesh holds several time steps and the scene asks for none:
// step 0 is rendered. Collective.
void WarnUnaskedSteps(const Scene& scene, MPI_Comm comm);

}  // namespace pbvr
