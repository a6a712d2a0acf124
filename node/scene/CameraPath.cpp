#include "node/scene/CameraPath.h"

#include <algorithm>
#include <cmath>

#include <nlohmann/json.hpp>

#include "node/scene/Scene.h"
#include "pbvr/Error.hpp"

namespace pbvr {
namespace {

using nlohmann::json;
using V3 = std::array<double, 3>;

[[noreturn]] void Fail(const std::string& origin, const std::string& what) { throw UsageError(origin + ": " + what); }

V3 Add(const V3& a, const V3& b) { return {a[0] + b[0], a[1] + b[1], a[2] + b[2]}; }
V3 Sub(const V3& a, const V3& b) { return {a[0] - b[0], a[1] - b[1], a[2] - b[2]}; }
V3 Scale(const V3& a, double s) { return {a[0] * s, a[1] * s, a[2] * s}; }
double Dot(const V3& a, const V3& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
V3 Cross(const V3& a, const V3& b) {
  return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}
V3 Unit(const V3& a) { return Scale(a, 1.0 / std::sqrt(Dot(a, a))); }

V3 ParseVec3(const json& j, const std::string& origin) {
  if (!j.is_array() || j.size() != 3) Fail(origin, "must be an array of 3 numbers");
  V3 v;
  for (int k = 0; k < 3; ++k) {
    if (!j[k].is_number() || !std::isfinite(j[k].get<double>())) Fail(origin, "must be an array of 3 finite numbers");
    v[k] = j[k].get<double>();
  }
  return v;
}

// Rodrigues' rotation of v by `radians` about the unit axis k.
V3 Rotate(const V3& v, const V3& k, double radians) {
  const double c = std::cos(radians), s = std::sin(radians);
  return Add(Add(Scale(v, c), Scale(Cross(k, v), s)), Scale(k, Dot(k, v) * (1 - c)));
}

// Cubic Hermite on [0, 1] (h: the interval's length in frames; m0, m1: tangents per frame).
V3 Hermite(const V3& p0, const V3& m0, const V3& p1, const V3& m1, double t, double h) {
  const double t2 = t * t, t3 = t2 * t;
  const double h00 = 2 * t3 - 3 * t2 + 1, h10 = t3 - 2 * t2 + t, h01 = -2 * t3 + 3 * t2, h11 = t3 - t2;
  return Add(Add(Scale(p0, h00), Scale(m0, h10 * h)), Add(Scale(p1, h01), Scale(m1, h11 * h)));
}

// Catmull-Rom tangent of key k for the values `value(i)` at frame positions u[i].
template <typename F>
V3 Tangent(const std::vector<double>& u, size_t k, F value) {
  const size_t lo = k == 0 ? 0 : k - 1, hi = std::min(k + 1, u.size() - 1);
  return Scale(Sub(value(hi), value(lo)), 1.0 / (u[hi] - u[lo]));
}

}  // namespace

CameraPath ParseCameraPath(const json& j, const std::string& origin) {
  const std::string where = origin + ": camera_path";
  if (!j.is_object()) Fail(where, "must be an object");
  for (auto it = j.begin(); it != j.end(); ++it)
    if (it.key() != "keys" && it.key() != "orbit" && it.key() != "frames") Fail(where + "." + it.key(), "unknown key");
  CameraPath path;
  if (j.contains("frames")) {
    const json& f = j["frames"];
    if (!f.is_number_unsigned() || f.get<uint64_t>() == 0 || f.get<uint64_t>() > uint64_t(kMaxCount))
      Fail(where + ".frames", "must be an integer in [1, " + std::to_string(kMaxCount) + "]");
    path.frames = int(f.get<uint64_t>());
  }
  if (j.contains("keys") == j.contains("orbit")) Fail(where, "needs either keys or orbit");
  if (j.contains("orbit")) {
    const json& o = j["orbit"];
    const std::string w = where + ".orbit";
    if (!o.is_object()) Fail(w, "must be an object");
    for (auto it = o.begin(); it != o.end(); ++it)
      if (it.key() != "axis" && it.key() != "degrees_per_frame") Fail(w + "." + it.key(), "unknown key");
    CameraOrbit orbit;
    if (o.contains("axis")) orbit.axis = ParseVec3(o["axis"], w + ".axis");
    const double n = std::sqrt(Dot(orbit.axis, orbit.axis));
    if (!(n > 0) || !std::isfinite(n)) Fail(w + ".axis", "must be a non-zero vector");
    orbit.axis = Scale(orbit.axis, 1.0 / n);
    if (!o.contains("degrees_per_frame") || !o["degrees_per_frame"].is_number() ||
        !std::isfinite(o["degrees_per_frame"].get<double>()))
      Fail(w + ".degrees_per_frame", "required: a finite number of degrees");
    orbit.degreesPerFrame = o["degrees_per_frame"].get<double>();
    path.orbit = orbit;
    return path;
  }
  const json& keys = j["keys"];
  if (!keys.is_array() || keys.empty()) Fail(where + ".keys", "must be a non-empty array of key frames");
  for (size_t i = 0; i < keys.size(); ++i) {
    const std::string w = where + ".keys[" + std::to_string(i) + "]";
    json camera = keys[i];
    if (!camera.is_object()) Fail(w, "must be an object");
    if (camera.contains("frame") == camera.contains("fraction")) Fail(w, "needs either frame or fraction");
    CameraKey key;
    key.fraction = camera.contains("fraction");
    const json& at = key.fraction ? camera["fraction"] : camera["frame"];
    if (key.fraction ? !(at.is_number() && at.get<double>() >= 0 && at.get<double>() <= 1)
                     : !(at.is_number_unsigned() && at.get<uint64_t>() < uint64_t(kMaxCount)))
      Fail(w + (key.fraction ? ".fraction" : ".frame"),
           key.fraction ? "must be a number in [0, 1]" : "must be a frame index, an integer >= 0");
    key.at = at.get<double>();
    camera.erase(key.fraction ? "fraction" : "frame");
    key.camera = ParseCameraObject(camera, w);
    path.keys.push_back(key);
  }
  return path;
}

CameraSpec CameraAt(const CameraPath& path, int frame, int frames, const CameraSpec& start) {
  if (path.orbit) {
    const double radians = frame * path.orbit->degreesPerFrame * M_PI / 180.0;
    CameraSpec c = start;
    c.position = Add(start.focalPoint, Rotate(Sub(start.position, start.focalPoint), path.orbit->axis, radians));
    c.viewUp = Rotate(start.viewUp, path.orbit->axis, radians);
    return c;
  }
  const std::vector<CameraKey>& keys = path.keys;
  std::vector<double> u;
  for (const CameraKey& k : keys) u.push_back(k.fraction ? k.at * std::max(frames - 1, 0) : k.at);
  for (size_t i = 1; i < u.size(); ++i)
    if (!(u[i] > u[i - 1]))
      throw UsageError("camera_path.keys[" + std::to_string(i) + "]: key frames must be at increasing frames (frame " +
                       std::to_string(u[i]) + " after " + std::to_string(u[i - 1]) + " of " + std::to_string(frames) + ")");
  const double x = frame;
  if (x <= u.front()) return keys.front().camera;
  if (x >= u.back()) return keys.back().camera;
  size_t k = 0;
  while (!(x >= u[k] && x < u[k + 1])) ++k;
  if (x == u[k]) return keys[k].camera;
  const double h = u[k + 1] - u[k], t = (x - u[k]) / h;
  const CameraSpec &a = keys[k].camera, &b = keys[k + 1].camera;
  CameraSpec c = a;
  const auto position = [&](size_t i) { return keys[i].camera.position; };
  const auto focal = [&](size_t i) { return keys[i].camera.focalPoint; };
  const auto up = [&](size_t i) { return keys[i].camera.viewUp; };
  c.position = Hermite(a.position, Tangent(u, k, position), b.position, Tangent(u, k + 1, position), t, h);
  c.focalPoint = Hermite(a.focalPoint, Tangent(u, k, focal), b.focalPoint, Tangent(u, k + 1, focal), t, h);
  const V3 upRaw = Hermite(a.viewUp, Tangent(u, k, up), b.viewUp, Tangent(u, k + 1, up), t, h);
  const V3 dir = Unit(Sub(c.focalPoint, c.position));
  const V3 upOrtho = Sub(upRaw, Scale(dir, Dot(upRaw, dir)));
  const double n = std::sqrt(Dot(upOrtho, upOrtho));
  c.viewUp = n > 0 && std::isfinite(n) ? Scale(upOrtho, 1.0 / n) : a.viewUp;
  c.viewAngle = a.viewAngle + t * (b.viewAngle - a.viewAngle);
  if (a.parallelScale && b.parallelScale) c.parallelScale = *a.parallelScale + t * (*b.parallelScale - *a.parallelScale);
  return c;
}

}  // namespace pbvr
