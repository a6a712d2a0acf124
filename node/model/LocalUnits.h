// Scale-free numerics: before any float maths the host maps world lengths and field values into
// local units of order one, in double, so that an image does not change when the mesh is moved
// or scaled (with unit_distance and camera), or the field scaled (with the range).
//   length:  x_local = (x_world - origin) / scale   (origin: the bounds' centre, scale: their largest extent)
//   field:   u = (s - lo) / width                   ([lo, lo + width]: the transfer function's range)
// Origin and scale come from the bounds all ranks agree on, and the field frame from the agreed
// field range or the scene's range, so the float inputs of every rank, hence the image bytes, do not
// depend on the rank count.
#pragma once
#include <array>

#include "node/mesh/MeshPartition.h"
#include "pbvr/Settings.hpp"

namespace pbvr {

// The length unit of bounds (xmin, xmax, ...): their largest extent, 1 where they have none (a
// single point, or no cells). DataError where the extent overflows double.
double LengthScaleOf(const std::array<double, 6>& bounds);

// u = (s - lo) / width maps the transfer function's range onto [0, 1].
struct FieldFrame {
  double lo = 0, width = 1;
  bool operator==(const FieldFrame& o) const { return lo == o.lo && width == o.width; }
  bool operator!=(const FieldFrame& o) const { return !(*this == o); }
};

// The scene's range when it has one (UsageError if it is not finite and increasing, or its width
// overflows double), else the field's range [fieldLo, fieldHi] (DataError where it is not finite or
// its width overflows). A constant field without a range is widened as ParaView does
// (vtkSMCoreUtilities::AdjustRange): the upper end moves 65536 units in the last place up, so the
// field sits at the transfer function's first control point.
FieldFrame FieldFrameOf(const TransferFunctionSpec& spec, double fieldLo, double fieldHi);
// The frame of the field's own range before a transfer function is known; never throws: where that
// range has no frame (not finite, or too wide) the frame is {lo, DBL_MAX} (or the identity), and
// the transfer function's frame, or its error, comes with the first frame.
FieldFrame ProvisionalFieldFrame(double fieldLo, double fieldHi);

// mesh.scalars = float((value - lo) / width) from the field in its own units (mesh.fieldValues,
// else the borrowed float array; a partition with neither takes them from its scalars once), clamped to +-2^40 (the transfer function is constant outside
// [0, 1]; the clamp moves an interpolated crossing of 0 or 1 by < 2^-40 of a cell). A borrowed field
// stays read in place where the frame is the identity (lo 0, width 1). Records the frame.
void NormaliseField(MeshPartition& mesh, const FieldFrame& frame);

// The transfer function in local units: unit_distance / lengthScale and the range [0, 1] (the
// frame's image of the scene's or the field's range). UsageError where unit_distance in local
// units leaves float's range (the extinction would overflow or vanish).
TransferFunctionSpec LocalTransferFunction(const TransferFunctionSpec& spec, double lengthScale,
                                           const FieldFrame& frame);

}  // namespace pbvr
