// The time steps a mesh path stands for: a .pvd collection, an Exodus file's time steps, a file
// pattern ("out_%04d.pvtu"), or one step of any other mesh file.
#pragma once
#include <string>
#include <vector>

namespace pbvr {

// One time step: its time value and the files that hold it. Several files are pieces of one mesh
// (a .pvd step's parts, each a .vtu or a .pvtu), in part order; an Exodus step names its file and
// its index in the file.
struct SeriesStep {
  double time = 0;
  std::vector<std::string> files;
  int exodusStep = -1;  // >= 0: the step of an Exodus file (files[0])
};

struct TimeSeries {
  std::string path;
  std::vector<SeriesStep> steps;  // in time order; at least one
};

// The steps of `path`:
//  - .pvd: its <DataSet timestep="T" part="P" file="F"/> entries grouped by timestep (time order),
//    parts in part order, files relative to the .pvd;
//  - .e .exo .ex2: the file's time values (vtkExodusIIReader TIME_STEPS), one step at time 0 when
//    it has none;
//  - a path with one printf integer conversion (%d, %05d, %i, %u): the existing files it formats
//    to, in number order, each at time = its number;
//  - any other mesh file: one step at time 0.
// Not collective. DataError for an unreadable or empty collection, UsageError for a bad pattern.
TimeSeries OpenTimeSeries(const std::string& path);

// A path with a '%' conversion (a file pattern, for meshes and image outputs alike).
bool IsFilePattern(const std::string& path);
// Checks that `pattern` holds exactly one integer conversion (%d %i %u, optional 0 flag and
// width) and no other '%' but "%%"; UsageError prefixed with `origin` otherwise.
void CheckFilePattern(const std::string& pattern, const std::string& origin);
// `pattern` with its conversion replaced by `n`.
std::string FormatFilePattern(const std::string& pattern, long long n);

}  // namespace pbvr
