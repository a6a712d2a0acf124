#include "node/scene/Camera.h"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <string>

#include "pbvr/Error.hpp"

namespace pbvr {
namespace {

using V3 = std::array<double, 3>;

constexpr double kClippingRangeExpansion = 0.5;       // vtkRenderer's default
constexpr double kNearClippingPlaneTolerance = 0.001;  // vtkRenderer's, for a 24-bit depth buffer

V3 Sub(const V3& a, const V3& b) { return {a[0] - b[0], a[1] - b[1], a[2] - b[2]}; }
V3 Cross(const V3& a, const V3& b) {
  return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}
double Norm(const V3& a) { return std::sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]); }
V3 Unit(const V3& a, const char* what) {
  double n = Norm(a);
  if (!(n > 0) || !std::isfinite(n)) throw UsageError(std::string("camera: ") + what);
  return {a[0] / n, a[1] / n, a[2] / n};
}
void Store(float out[3], const V3& v) { for (int k = 0; k < 3; ++k) out[k] = static_cast<float>(v[k]); }

std::string Num(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

// The view in local units must fit float: the kernels cube view depths (the perspective density
// weight), so a camera more than 2^40 mesh extents away, or a parallel scale under 2^-40 of the
// extent, cannot be rendered.
void CheckLocalView(const device::ViewParams& vp, double scale) {
  const float limit = 1099511627776.0f;  // 2^40
  for (int k = 0; k < 3; ++k)
    if (!(std::fabs(vp.eye[k]) <= limit))
      throw UsageError("camera: position is more than 2^40 mesh extents (" + Num(scale) +
                       ") from the mesh centre, beyond what float can hold");
  if (!(vp.pixelScale > 0 && vp.pixelScale <= limit) || !(vp.nearZ < limit))
    throw UsageError("camera: parallel_scale or focal distance beyond 2^+-40 mesh extents (" + Num(scale) +
                     "), beyond what float can hold");
}

}  // namespace

CameraSpec FitCamera(const std::array<double, 6>& b) {
  CameraSpec c;
  V3 centre{0.5 * (b[0] + b[1]), 0.5 * (b[2] + b[3]), 0.5 * (b[4] + b[5])};
  double radius = 0.5 * Norm({b[1] - b[0], b[3] - b[2], b[5] - b[4]});
  if (!(radius > 0)) radius = 0.5;
  double distance = radius / std::sin(0.5 * c.viewAngle * M_PI / 180.0);
  c.focalPoint = centre;
  c.position = {centre[0], centre[1], centre[2] + distance};
  c.viewUp = {0, 1, 0};
  c.parallelScale = radius;
  return c;
}

// vtkRenderer::ResetCameraClippingRange: the box corners' depths along the view direction give
// [near, far] (far at least 1e-18; near not behind the eye); the minimum gap of a perspective view
// (0.2 tan(angle/2) far); the expansion by 0.99 / 1.01 and half the range each way
// (ClippingRangeExpansion 0.5; far widened with the new near, as VTK does); near at least
// NearClippingPlaneTolerance (0.001, a depth buffer deeper than 16 bits) times far.
ClippingPlanes ClippingRange(const CameraSpec& camera, const std::array<double, 6>& b) {
  const V3 dir = Unit(Sub(camera.focalPoint, camera.position), "position and focal_point coincide");
  double range[2] = {INFINITY, 1e-18};
  for (int k = 0; k < 8; ++k) {
    const V3 corner{b[k & 1], b[2 + ((k >> 1) & 1)], b[4 + ((k >> 2) & 1)]};
    const V3 v = Sub(corner, camera.position);
    const double depth = v[0] * dir[0] + v[1] * dir[1] + v[2] * dir[2];
    range[0] = std::min(range[0], depth);
    range[1] = std::max(range[1], depth);
  }
  const double minGap = camera.parallel ? 0.1 * camera.parallelScale.value_or(1.0)
                                        : 0.2 * std::tan(0.5 * camera.viewAngle * M_PI / 180.0) * range[1];
  if (range[1] - range[0] < minGap) {
    const double grow = minGap - range[1] + range[0];
    range[1] += grow / 2.0;
    range[0] -= grow / 2.0;
  }
  if (range[0] < 0.0) range[0] = 0.0;
  range[0] = 0.99 * range[0] - (range[1] - range[0]) * kClippingRangeExpansion;
  range[1] = 1.01 * range[1] + (range[1] - range[0]) * kClippingRangeExpansion;
  if (range[0] >= range[1]) range[0] = 0.01 * range[1];
  if (range[0] < kNearClippingPlaneTolerance * range[1]) range[0] = kNearClippingPlaneTolerance * range[1];
  return {range[0], range[1]};
}

// The near plane is found in local units (lengths relative to `origin`, divided by `scale`), so
// that VTK's absolute floor (far >= 1e-18) does not clip meshes of any size.
device::ViewParams MakeViewParams(const CameraSpec& camera, int width, int height, const V3& origin,
                                  const std::array<double, 6>& dataBounds, double scale) {
  device::ViewParams vp = MakeViewParams(camera, width, height, origin, scale);
  CameraSpec local = camera;
  std::array<double, 6> localBounds{};
  for (int k = 0; k < 3; ++k) {
    local.position[k] = (camera.position[k] - origin[k]) / scale;
    local.focalPoint[k] = (camera.focalPoint[k] - origin[k]) / scale;
    localBounds[2 * k] = (dataBounds[2 * k] - origin[k]) / scale;
    localBounds[2 * k + 1] = (dataBounds[2 * k + 1] - origin[k]) / scale;
  }
  if (local.parallelScale) local.parallelScale = *local.parallelScale / scale;
  vp.nearZ = static_cast<float>(ClippingRange(local, localBounds).nearZ);
  return vp;
}

device::ViewParams MakeViewParams(const CameraSpec& camera, int width, int height, const V3& origin, double scale) {
  device::ViewParams vp{};
  V3 dirRaw = Sub(camera.focalPoint, camera.position);
  double focalDistance = Norm(dirRaw);
  V3 dir = Unit(dirRaw, "position and focal_point coincide");
  V3 right = Unit(Cross(dir, camera.viewUp), "view_up is parallel to the view direction");
  V3 up = Cross(right, dir);
  const V3 eye = Sub(camera.position, origin);
  Store(vp.eye, {eye[0] / scale, eye[1] / scale, eye[2] / scale});  // local units (LocalUnits.h)
  Store(vp.dir, dir);
  Store(vp.right, right);
  Store(vp.up, up);
  vp.halfW = 0.5f * static_cast<float>(width);
  vp.halfH = 0.5f * static_cast<float>(height);
  vp.width = width;
  vp.height = height;
  vp.perspective = camera.parallel ? 0 : 1;
  if (camera.parallel) {
    double parallelScale = camera.parallelScale.value_or(1.0);
    vp.pixelScale = static_cast<float>(0.5 * height / (parallelScale / scale));
  } else {
    vp.pixelScale = static_cast<float>(0.5 * height / std::tan(0.5 * camera.viewAngle * M_PI / 180.0));
  }
  vp.nearZ = static_cast<float>(0.01 * focalDistance / scale);
  CheckLocalView(vp, scale);
  return vp;
}

}  // namespace pbvr
