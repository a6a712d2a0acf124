#include "node/scene/Camera.h"

#include <cmath>
#include <sstream>
#include <string>

#include "pbvr/Error.hpp"

namespace pbvr {
namespace {

using V3 = std::array<double, 3>;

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
