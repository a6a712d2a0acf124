#include "node/model/LocalUnits.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include "pbvr/Error.hpp"

namespace pbvr {
namespace {

std::string Num(double v) {
  std::ostringstream s;
  s.precision(17);
  s << v;
  return s.str();
}

constexpr double kFieldClamp = 1099511627776.0;   // 2^40
constexpr double kMaxLocalUnitDistance = 18446744073709551616.0;  // 2^64 (and its inverse)
constexpr int kConstantFieldUlps = 65536;           // vtkSMCoreUtilities::AdjustRange

}  // namespace

double LengthScaleOf(const std::array<double, 6>& b) {
  double extent = 0;
  for (int d = 0; d < 3; ++d) {
    if (!(b[2 * d + 1] >= b[2 * d])) return 1.0;  // no cells: empty bounds
    extent = std::max(extent, b[2 * d + 1] - b[2 * d]);
  }
  if (!std::isfinite(extent))
    throw DataError("mesh: bounds [" + Num(b[0]) + ", " + Num(b[1]) + "] x [" + Num(b[2]) + ", " + Num(b[3]) +
                    "] x [" + Num(b[4]) + ", " + Num(b[5]) + "]: the extent overflows double");
  return extent > 0 ? extent : 1.0;
}

FieldFrame FieldFrameOf(const TransferFunctionSpec& spec, double fieldLo, double fieldHi) {
  double lo, hi;
  if (spec.range) {
    lo = (*spec.range)[0];
    hi = (*spec.range)[1];
    if (!(std::isfinite(lo) && std::isfinite(hi) && lo < hi))
      throw UsageError("transfer_function.range: [" + Num(lo) + ", " + Num(hi) + "] is not an increasing finite range");
    if (!std::isfinite(hi - lo))
      throw UsageError("transfer_function.range: [" + Num(lo) + ", " + Num(hi) + "]: its width overflows double");
    return {lo, hi - lo};
  }
  if (!std::isfinite(fieldLo) || !std::isfinite(fieldHi))
    throw DataError("transfer_function: field range [" + Num(fieldLo) + ", " + Num(fieldHi) + "] is not finite");
  lo = std::min(fieldLo, fieldHi);
  hi = std::max(fieldLo, fieldHi);
  if (lo == hi) {
    for (int i = 0; i < kConstantFieldUlps && std::isfinite(hi); ++i) hi = std::nextafter(hi, INFINITY);
    if (!std::isfinite(hi)) hi = lo, lo = std::nextafter(hi, -INFINITY);  // at the top of double: widen down
  }
  if (!std::isfinite(hi - lo))
    throw DataError("transfer_function: field range [" + Num(lo) + ", " + Num(hi) +
                    "]: its width overflows double (give transfer_function.range)");
  return {lo, hi - lo};
}

FieldFrame ProvisionalFieldFrame(double fieldLo, double fieldHi) {
  if (!(std::isfinite(fieldLo) && std::isfinite(fieldHi) && fieldLo <= fieldHi)) return {};
  if (!std::isfinite(fieldHi - fieldLo)) return {fieldLo, std::numeric_limits<double>::max()};
  return FieldFrameOf(TransferFunctionSpec{}, fieldLo, fieldHi);
}

void NormaliseField(MeshPartition& mesh, const FieldFrame& frame) {
  const size_t n = mesh.ScalarCount();
  const bool borrowed = mesh.borrowedScalars && mesh.fieldValues.empty();
  if (!borrowed && mesh.fieldValues.size() != n) {  // a partition built without them: from its scalars
    mesh.fieldValues.resize(n);
    for (size_t i = 0; i < n; ++i)
      mesh.fieldValues[i] = i < mesh.scalars.size() ? double(mesh.scalars[i]) * mesh.fieldFrame[1] + mesh.fieldFrame[0] : 0.0;
  }
  mesh.fieldFrame = {frame.lo, frame.width};
  if (borrowed && frame == FieldFrame{}) {
    mesh.scalars.clear();
    return;
  }
  mesh.scalars.resize(n);
  for (size_t i = 0; i < n; ++i) {
    const double s = borrowed ? double(mesh.borrowedScalars[i]) : mesh.fieldValues[i];
    const double u = (s - frame.lo) / frame.width;
    mesh.scalars[i] = std::isfinite(s) ? float(std::clamp(u, -kFieldClamp, kFieldClamp))
                      : std::isnan(s) ? std::numeric_limits<float>::quiet_NaN()  // kept: "nan" modes (docs/scene.md)
                                      : 0.0f;
  }
}

TransferFunctionSpec LocalTransferFunction(const TransferFunctionSpec& spec, double lengthScale,
                                           const FieldFrame& frame) {
  TransferFunctionSpec local = spec;
  const double d = spec.unitDistance / lengthScale;
  if (!(d >= 1.0 / kMaxLocalUnitDistance && d <= kMaxLocalUnitDistance))
    throw UsageError("transfer_function.unit_distance: " + Num(spec.unitDistance) + " is " + Num(d) +
                     " times the mesh's extent " + Num(lengthScale) +
                     ", beyond what float can hold (keep it within 2^-64 .. 2^64 of the extent)");
  local.unitDistance = d;
  if (spec.range) {
    local.range = std::array<double, 2>{((*spec.range)[0] - frame.lo) / frame.width,
                                        ((*spec.range)[1] - frame.lo) / frame.width};
  } else {
    local.range = std::array<double, 2>{0.0, 1.0};
  }
  return local;
}

}  // namespace pbvr
