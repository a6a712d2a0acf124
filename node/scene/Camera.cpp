#include "node/scene/Camera.h"

#include <cmath>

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

device::ViewParams MakeViewParams(const CameraSpec& camera, int width, int height, const V3& origin) {
  device::ViewParams vp{};
  V3 dirRaw = Sub(camera.focalPoint, camera.position);
  double focalDistance = Norm(dirRaw);
  V3 dir = Unit(dirRaw, "position and focal_point coincide");
  V3 right = Unit(Cross(dir, camera.viewUp), "view_up is parallel to the view direction");
  V3 up = Cross(right, dir);
  Store(vp.eye, Sub(camera.position, origin));
  Store(vp.dir, dir);
  Store(vp.right, right);
  Store(vp.up, up);
  vp.halfW = 0.5f * static_cast<float>(width);
  vp.halfH = 0.5f * static_cast<float>(height);
  vp.width = width;
  vp.height = height;
  vp.perspective = camera.parallel ? 0 : 1;
  if (camera.parallel) {
    double scale = camera.parallelScale.value_or(1.0);
    vp.pixelScale = static_cast<float>(0.5 * height / scale);
  } else {
    vp.pixelScale = static_cast<float>(0.5 * height / std::tan(0.5 * camera.viewAngle * M_PI / 180.0));
  }
  vp.nearZ = static_cast<float>(0.01 * focalDistance);
  return vp;
}

}  // namespace pbvr
