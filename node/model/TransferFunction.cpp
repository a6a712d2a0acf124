// Transfer function: scene/preset parsing, ParaView rescaling, the refined tau~ table, colour
// resampling (VTK colour-space interpolation) and the range-max table for culling.
#include "node/model/TransferFunction.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <limits>
#include <optional>
#include <sstream>

#include <nlohmann/json.hpp>

#include "node/device/DeviceMath.h"
#include "node/model/PresetLibrary.h"
#include "pbvr/Error.hpp"


namespace pbvr {
namespace {

using Json = nlohmann::json;
using Rgb = std::array<double, 3>;

constexpr double kAlphaMax = 1.0 - 1e-6;  // alpha = 1 means tau = -ln(1e-6)/d = 13.8/d
constexpr double kTauRelError = 1e-4;     // target |tau~ - tau| / tau
constexpr size_t kMaxBreakpoints = 8192;  // cap of the tau~ table
constexpr int kColourPieces = 1024;       // resampling of non-RGB colour spaces

std::string Num(double v) {
  std::ostringstream o;
  o << v;
  return o.str();
}

[[noreturn]] void Fail(const std::string& where, const std::string& what) {
  throw UsageError(where + ": " + what);
}

// ---- parsing -------------------------------------------------------------------------------

// A flat array of numbers in groups of four (x and three values per point), >= 1 point.
std::vector<double> ReadQuadruples(const Json& j, const std::string& name) {
  if (!j.is_array()) Fail(name, "expected an array of numbers");
  if (j.empty() || j.size() % 4 != 0)
    Fail(name, "length " + std::to_string(j.size()) + " is not a positive multiple of 4");
  std::vector<double> out;
  out.reserve(j.size());
  for (size_t i = 0; i < j.size(); ++i) {
    std::string at = name + "[" + std::to_string(i / 4) + "]";
    if (!j[i].is_number()) Fail(at, "entry " + std::to_string(i % 4) + " is not a number");
    double v = j[i].get<double>();
    if (!std::isfinite(v)) Fail(at, "entry " + std::to_string(i % 4) + " is not finite");
    out.push_back(v);
  }
  return out;
}

void CheckAscending(const std::vector<double>& q, const std::string& name) {
  for (size_t k = 1; 4 * k < q.size(); ++k)
    if (q[4 * k] < q[4 * (k - 1)])
      Fail(name + "[" + std::to_string(k) + "]",
           "x " + Num(q[4 * k]) + " below the previous x " + Num(q[4 * (k - 1)]));
}

void CheckUnit(double v, const std::string& at, const char* what) {
  if (v < 0.0 || v > 1.0) Fail(at, std::string(what) + " " + Num(v) + " outside [0, 1]");
}

std::vector<double> ParseRgbPoints(const Json& j, const std::string& name) {
  std::vector<double> q = ReadQuadruples(j, name);
  CheckAscending(q, name);
  for (size_t k = 0; 4 * k < q.size(); ++k) {
    std::string at = name + "[" + std::to_string(k) + "]";
    CheckUnit(q[4 * k + 1], at, "r");
    CheckUnit(q[4 * k + 2], at, "g");
    CheckUnit(q[4 * k + 3], at, "b");
  }
  return q;
}

std::vector<double> ParseOpacityPoints(const Json& j, const std::string& name) {
  std::vector<double> q = ReadQuadruples(j, name);
  CheckAscending(q, name);
  for (size_t k = 0; 4 * k < q.size(); ++k) {
    std::string at = name + "[" + std::to_string(k) + "]";
    CheckUnit(q[4 * k + 1], at, "alpha");
    double mid = q[4 * k + 2], sharp = q[4 * k + 3];
    if (!(mid > 0.0 && mid < 1.0)) Fail(at, "midpoint " + Num(mid) + " outside (0, 1)");
    if (sharp != 0.0) Fail(at, "sharpness " + Num(sharp) + " not supported (only 0)");
  }
  return q;
}

std::string ParseColorSpace(const Json& j, const std::string& name) {
  if (!j.is_string()) Fail(name, "expected a string");
  std::string s = j.get<std::string>(), low = s;
  std::transform(low.begin(), low.end(), low.begin(), [](unsigned char c) { return std::tolower(c); });
  if (low == "rgb") return "RGB";
  if (low == "lab" || low == "cielab") return "Lab";
  if (low == "diverging") return "Diverging";
  if (low == "hsv") return "HSV";
  Fail(name, "'" + s + "' not supported (RGB, Lab, CIELAB, Diverging, HSV)");
}

std::string JoinNames(const std::vector<std::string>& names) {
  std::string s;
  for (const std::string& n : names) s += (s.empty() ? "'" : ", '") + n + "'";
  return s;
}

// A ParaView colour-map export (an array of objects, or one object) from file `p`.
Json ReadPresetFile(const std::filesystem::path& p, const std::string& key) {
  std::error_code ec;
  if (std::filesystem::is_directory(p, ec)) Fail(key, "'" + p.string() + "' is a directory");
  std::ifstream in(p);
  if (!in) Fail(key, "cannot read '" + p.string() + "'");
  Json doc = Json::parse(in, nullptr, false);
  if (doc.is_discarded()) Fail(key, "'" + p.string() + "' is not valid JSON");
  if (doc.is_object()) doc = Json::array({doc});
  if (!doc.is_array() || doc.empty() || !doc[0].is_object()) Fail(key, "'" + p.string() + "' holds no colour-map object");
  return doc;
}

// The object named `name` among `maps` (its "Name"); an unknown name lists the names there are.
Json PickByName(const Json& maps, const std::string& name, const std::string& key, const std::string& where) {
  std::vector<std::string> names;
  for (const Json& m : maps) {
    if (!m.is_object()) continue;
    const std::string n = m.contains("Name") && m["Name"].is_string() ? m["Name"].get<std::string>() : "";
    if (n == name) return m;
    names.push_back(n);
  }
  Fail(key, "no colour map named '" + name + "' in " + where + " (it holds " + JoinNames(names) + ")");
}

// The preset's colour-map object:
//   "NAME"                        a built-in preset (ParaView's names), else a file's first object;
//   {"name": "NAME"}              a built-in preset;
//   {"file": "F", "name": "NAME"} the object of that Name in a multi-object ParaView export F;
//   {"file": "F"}                 F's first object.
Json LoadPreset(const Json& j, const std::string& sceneDir) {
  const std::string key = "transfer_function.preset";
  auto resolve = [&](const std::string& f) {
    std::filesystem::path p(f);
    return p.is_relative() ? std::filesystem::path(sceneDir) / p : p;
  };
  if (j.is_string()) {
    const std::string s = j.get<std::string>();
    if (const Json* builtin = FindBuiltinPreset(s)) return *builtin;
    std::error_code ec;
    const std::filesystem::path p = resolve(s);
    if (!std::filesystem::exists(p, ec))
      Fail(key, "'" + s + "' is neither a built-in preset (" + JoinNames(BuiltinPresetNames()) +
                    ") nor a readable file ('" + p.string() + "')");
    return ReadPresetFile(p, key)[0];
  }
  if (!j.is_object()) Fail(key, "expected a preset name, a file name or {\"file\": ..., \"name\": ...}");
  for (const auto& [k, v] : j.items())
    if (k != "file" && k != "name") Fail(key, "unknown key '" + k + "' (file, name)");
  if (j.contains("file") && !j["file"].is_string()) Fail(key + ".file", "expected a file name");
  if (j.contains("name") && !j["name"].is_string()) Fail(key + ".name", "expected a colour-map name");
  if (!j.contains("file")) {
    if (!j.contains("name")) Fail(key, "needs \"name\" or \"file\"");
    const std::string name = j["name"].get<std::string>();
    if (const Json* builtin = FindBuiltinPreset(name)) return *builtin;
    Fail(key + ".name", "no built-in preset named '" + name + "' (there are " + JoinNames(BuiltinPresetNames()) + ")");
  }
  const std::filesystem::path p = resolve(j["file"].get<std::string>());
  const Json maps = ReadPresetFile(p, key);
  if (!j.contains("name")) return maps[0];
  return PickByName(maps, j["name"].get<std::string>(), key + ".name", "'" + p.string() + "'");
}

// [r, g, b], each in [0, 1].
std::array<double, 3> ParseRgb(const Json& j, const std::string& name) {
  if (!j.is_array() || j.size() != 3) Fail(name, "expected [r, g, b]");
  std::array<double, 3> c{};
  for (size_t k = 0; k < 3; ++k) {
    if (!j[k].is_number() || !std::isfinite(j[k].get<double>())) Fail(name, "expected [r, g, b] of numbers");
    c[k] = j[k].get<double>();
    CheckUnit(c[k], name, "channel");
  }
  return c;
}

// ---- colour spaces (vtkMath / vtkColorTransferFunction semantics) ---------------------------

double SrgbToLinear(double c) { return c > 0.04045 ? std::pow((c + 0.055) / 1.055, 2.4) : c / 12.92; }
double LinearToSrgb(double c) { return c > 0.0031308 ? 1.055 * std::pow(c, 1.0 / 2.4) - 0.055 : 12.92 * c; }
double LabF(double t) { return t > 0.008856 ? std::cbrt(t) : 7.787 * t + 16.0 / 116.0; }
double LabFInv(double t) { return t * t * t > 0.008856 ? t * t * t : (t - 16.0 / 116.0) / 7.787; }
constexpr Rgb kWhiteD65{0.9505, 1.000, 1.089};

// vtkMath::RGBToLab: sRGB gamma -> XYZ (D65, 2 degree observer) -> CIE L*a*b*.
Rgb RgbToLab(const Rgb& c) {
  double r = SrgbToLinear(c[0]), g = SrgbToLinear(c[1]), b = SrgbToLinear(c[2]);
  double x = LabF((r * 0.4124 + g * 0.3576 + b * 0.1805) / kWhiteD65[0]);
  double y = LabF((r * 0.2126 + g * 0.7152 + b * 0.0722) / kWhiteD65[1]);
  double z = LabF((r * 0.0193 + g * 0.1192 + b * 0.9505) / kWhiteD65[2]);
  return {116.0 * y - 16.0, 500.0 * (x - y), 200.0 * (y - z)};
}

// vtkMath::LabToRGB, including XYZToRGB's clipping (scale down above 1, clamp below 0).
Rgb LabToRgb(const Rgb& lab) {
  double fy = (lab[0] + 16.0) / 116.0, fx = lab[1] / 500.0 + fy, fz = fy - lab[2] / 200.0;
  double x = kWhiteD65[0] * LabFInv(fx), y = kWhiteD65[1] * LabFInv(fy), z = kWhiteD65[2] * LabFInv(fz);
  Rgb c{LinearToSrgb(x * 3.2406 + y * -1.5372 + z * -0.4986),
        LinearToSrgb(x * -0.9689 + y * 1.8758 + z * 0.0415),
        LinearToSrgb(x * 0.0557 + y * -0.2040 + z * 1.0570)};
  double m = std::max({c[0], c[1], c[2]});
  for (double& v : c) v = std::max(0.0, m > 1.0 ? v / m : v);
  return c;
}

// vtkMath::RGBToHSV / HSVToRGB (h in [0, 1)).
Rgb RgbToHsv(const Rgb& c) {
  double cmax = std::max({c[0], c[1], c[2]}), cmin = std::min({c[0], c[1], c[2]});
  double s = cmax > 0.0 ? (cmax - cmin) / cmax : 0.0, h = 0.0;
  if (s > 0.0) {
    double d = cmax - cmin;
    if (c[0] == cmax) h = (c[1] - c[2]) / (6.0 * d);
    else if (c[1] == cmax) h = 1.0 / 3.0 + (c[2] - c[0]) / (6.0 * d);
    else h = 2.0 / 3.0 + (c[0] - c[1]) / (6.0 * d);
    if (h < 0.0) h += 1.0;
  }
  return {h, s, cmax};
}

Rgb HsvToRgb(const Rgb& hsv) {
  double h = hsv[0], r, g, b;
  if (h > 1.0 / 6.0 && h <= 1.0 / 3.0) { g = 1.0; r = (1.0 / 3.0 - h) * 6.0; b = 0.0; }
  else if (h > 1.0 / 3.0 && h <= 0.5) { g = 1.0; b = (h - 1.0 / 3.0) * 6.0; r = 0.0; }
  else if (h > 0.5 && h <= 2.0 / 3.0) { b = 1.0; g = (2.0 / 3.0 - h) * 6.0; r = 0.0; }
  else if (h > 2.0 / 3.0 && h <= 5.0 / 6.0) { b = 1.0; r = (h - 2.0 / 3.0) * 6.0; g = 0.0; }
  else if (h > 5.0 / 6.0 && h <= 1.0) { r = 1.0; b = (1.0 - h) * 6.0; g = 0.0; }
  else { r = 1.0; g = h * 6.0; b = 0.0; }
  Rgb c{r, g, b};
  for (double& v : c) v = (hsv[1] * v + 1.0 - hsv[1]) * hsv[2];
  return c;
}

// vtkColorTransferFunction's HSV interpolation with HSVWrap off, ParaView's default (hue runs
// straight from one end to the other; VTK's own default wraps the shorter way round).
Rgb InterpolateHsv(const Rgb& c1, const Rgb& c2, double s) {
  Rgb a = RgbToHsv(c1), b = RgbToHsv(c2);
  return HsvToRgb({(1 - s) * a[0] + s * b[0], (1 - s) * a[1] + s * b[1], (1 - s) * a[2] + s * b[2]});
}

Rgb InterpolateLab(const Rgb& c1, const Rgb& c2, double s) {
  Rgb a = RgbToLab(c1), b = RgbToLab(c2);
  return LabToRgb({(1 - s) * a[0] + s * b[0], (1 - s) * a[1] + s * b[1], (1 - s) * a[2] + s * b[2]});
}

// Moreland's Msh (magnitude, saturation, hue) coordinates of L*a*b*.
Rgb LabToMsh(const Rgb& lab) {
  double m = std::sqrt(lab[0] * lab[0] + lab[1] * lab[1] + lab[2] * lab[2]);
  double s = m > 0.001 ? std::acos(lab[0] / m) : 0.0;
  double h = s > 0.001 ? std::atan2(lab[2], lab[1]) : 0.0;
  return {m, s, h};
}

Rgb MshToLab(const Rgb& msh) {
  return {msh[0] * std::cos(msh[1]), msh[0] * std::sin(msh[1]) * std::cos(msh[2]),
          msh[0] * std::sin(msh[1]) * std::sin(msh[2])};
}

double AngleDiff(double a1, double a2) {
  double d = std::fabs(a1 - a2);
  while (d >= 2.0 * M_PI) d -= 2.0 * M_PI;
  return d > M_PI ? 2.0 * M_PI - d : d;
}

// Hue for an unsaturated end so that the perceptual change stays near constant (VTK's AdjustHue).
double AdjustHue(const Rgb& msh, double unsatM) {
  if (msh[0] >= unsatM - 0.1) return msh[2];
  double spin = msh[1] * std::sqrt(unsatM * unsatM - msh[0] * msh[0]) / (msh[0] * std::sin(msh[1]));
  return msh[2] > -0.3 * M_PI ? msh[2] + spin : msh[2] - spin;
}

// vtkColorTransferFunction's diverging interpolation (Moreland 2009): white inserted between two
// distinct saturated colours, linear in Msh.
Rgb InterpolateDiverging(const Rgb& c1, const Rgb& c2, double s) {
  Rgb a = LabToMsh(RgbToLab(c1)), b = LabToMsh(RgbToLab(c2));
  if (a[1] > 0.05 && b[1] > 0.05 && AngleDiff(a[2], b[2]) > 0.33 * M_PI) {
    double mid = std::max({a[0], b[0], 88.0});
    if (s < 0.5) { b = {mid, 0.0, 0.0}; s = 2.0 * s; }
    else { a = {mid, 0.0, 0.0}; s = 2.0 * s - 1.0; }
  }
  if (a[1] < 0.05 && b[1] > 0.05) a[2] = AdjustHue(b, a[0]);
  else if (b[1] < 0.05 && a[1] > 0.05) b[2] = AdjustHue(a, b[0]);
  Rgb m{(1 - s) * a[0] + s * b[0], (1 - s) * a[1] + s * b[1], (1 - s) * a[2] + s * b[2]};
  return LabToRgb(MshToLab(m));
}

Rgb InterpolateColour(const std::string& space, const Rgb& c1, const Rgb& c2, double s) {
  Rgb c;
  if (space == "Lab") c = InterpolateLab(c1, c2, s);
  else if (space == "Diverging") c = InterpolateDiverging(c1, c2, s);
  else if (space == "HSV") c = InterpolateHsv(c1, c2, s);
  else c = {(1 - s) * c1[0] + s * c2[0], (1 - s) * c1[1] + s * c2[1], (1 - s) * c1[2] + s * c2[2]};
  for (double& v : c) v = std::clamp(v, 0.0, 1.0);
  return c;
}

// ---- knots on the data range --------------------------------------------------------------

double ToFloat(double x) { return static_cast<double>(static_cast<float>(x)); }

// A control point on the data range: x (float-representable) and its value(s).
struct Knot {
  double x;
  Rgb v;  // colour, or {alpha, 0, 0}
};

// ParaView's rescale: the points' x span [x0, xn] maps linearly onto [lo, hi]; knot x are rounded
// to float, the precision of the tables. A zero span (all x equal) keeps only the last point.
std::vector<Knot> Rescale(std::vector<Knot> k, double lo, double hi) {
  double x0 = k.front().x, xn = k.back().x;
  if (!(xn > x0)) return {Knot{ToFloat(lo), k.back().v}};
  for (Knot& p : k) p.x = ToFloat(std::clamp(lo + (p.x - x0) * ((hi - lo) / (xn - x0)), lo, hi));
  k.back().x = ToFloat(hi);
  return k;
}

// Opacity knots with ParaView midpoints made explicit. Sharpness 0 means alpha is piecewise linear
// with an extra breakpoint at x_i + m (x_{i+1} - x_i) carrying (a_i + a_{i+1}) / 2.
// Without "Points" the opacity is a linear ramp from 0 at lo to 1 at hi (not ParaView's default).
std::vector<Knot> OpacityKnots(const std::vector<double>& q, double lo, double hi) {
  std::vector<Knot> k;
  if (q.empty()) return {Knot{ToFloat(lo), {0, 0, 0}}, Knot{ToFloat(hi), {1, 0, 0}}};
  for (size_t i = 0; 4 * i < q.size(); ++i) {
    if (i > 0 && q[4 * i] > q[4 * i - 4] && q[4 * i - 2] != 0.5) {
      double m = q[4 * i - 2];
      k.push_back({q[4 * i - 4] + m * (q[4 * i] - q[4 * i - 4]), {0.5 * (q[4 * i - 3] + q[4 * i + 1]), 0, 0}});
    }
    k.push_back({q[4 * i], {q[4 * i + 1], 0, 0}});
  }
  return Rescale(std::move(k), lo, hi);
}

std::vector<Knot> ColourKnots(const std::vector<double>& q, double lo, double hi) {
  std::vector<Knot> k;
  for (size_t i = 0; 4 * i < q.size(); ++i) k.push_back({q[4 * i], {q[4 * i + 1], q[4 * i + 2], q[4 * i + 3]}});
  return Rescale(std::move(k), lo, hi);
}

// ---- tau~ refinement ------------------------------------------------------------------------

double OpacityTau(double alpha, double d) { return -std::log1p(-std::min(alpha, kAlphaMax)) / d; }

// Next chord end q > p in alpha so that linear interpolation of f = -ln(1 - alpha) on [p, q] has
// relative error <= eps: |chord - f| <= (q - p)^2 / (8 (1 - q)^2) (max f'' at q) and f >= f(p),
// i.e. 1 - q = (1 - p) / (1 + c) with c = sqrt(8 eps f(p)): geometric in 1 - alpha. From p near 0 the
// chord from 0 to q has relative error q/2 + q^2/3 + ... < eps for q = 1.9 eps (and any chord
// [p, q] inside it is better by convexity).
double NextAlpha(double p, double eps) {
  double c = std::sqrt(8.0 * eps * -std::log1p(-p));
  double q = 1.0 - (1.0 - p) / (1.0 + c);
  return p < 1.9 * eps ? std::max(q, 1.9 * eps) : q;
}

// Alpha values strictly inside (lo, hi) where tau~ needs a breakpoint, ascending, plus the clamp
// kink at kAlphaMax when the segment crosses it.
void RefineAlpha(double lo, double hi, double eps, std::vector<double>& out) {
  double top = std::min(hi, kAlphaMax);
  for (double p = NextAlpha(lo, eps); p < top; p = NextAlpha(p, eps)) out.push_back(p);
  if (lo < kAlphaMax && hi > kAlphaMax) out.push_back(kAlphaMax);
}

struct Point {
  double x, y;
};

// tau~ breakpoints of one opacity-knot segment strictly between its ends, in x order.
void RefineSegment(const Knot& a, const Knot& b, double d, double eps, std::vector<Point>& out) {
  double a0 = a.v[0], a1 = b.v[0];
  if (!(b.x > a.x) || a0 == a1) return;
  static thread_local std::vector<double> alphas;
  alphas.clear();
  RefineAlpha(std::min(a0, a1), std::max(a0, a1), eps, alphas);
  if (a1 < a0) std::reverse(alphas.begin(), alphas.end());
  for (double al : alphas) {
    double x = ToFloat(a.x + (al - a0) / (a1 - a0) * (b.x - a.x));
    if (x <= a.x || x >= b.x || (!out.empty() && x <= out.back().x)) continue;  // float collisions
    double alpha = std::clamp(a0 + (x - a.x) / (b.x - a.x) * (a1 - a0), std::min(a0, a1), std::max(a0, a1));
    out.push_back({x, OpacityTau(alpha, d)});
  }
}

// Knots plus refinement for tolerance eps (opacity semantics) or the knots alone (attenuation).
std::vector<Point> TauPoints(const std::vector<Knot>& k, const TransferFunctionSpec& spec, double eps) {
  bool opacity = spec.semantics == OpacitySemantics::kOpacity;
  auto tau = [&](double alpha) { return opacity ? OpacityTau(alpha, spec.unitDistance) : alpha / spec.unitDistance; };
  std::vector<Point> p{{k[0].x, tau(k[0].v[0])}};
  for (size_t i = 0; i + 1 < k.size(); ++i) {
    if (opacity) RefineSegment(k[i], k[i + 1], spec.unitDistance, eps, p);
    p.push_back({k[i + 1].x, tau(k[i + 1].v[0])});
  }
  return p;
}

// Refines with eps = 1e-4, loosening eps (count ~ eps^-1/2) only when the table would exceed the cap.
std::vector<Point> RefinedTau(const std::vector<Knot>& k, const TransferFunctionSpec& spec) {
  double eps = kTauRelError;
  std::vector<Point> p = TauPoints(k, spec, eps);
  while (p.size() > kMaxBreakpoints && eps < 1e6) {
    double f = static_cast<double>(p.size()) / kMaxBreakpoints;
    eps *= std::max(1.5, 1.1 * f * f);
    p = TauPoints(k, spec, eps);
  }
  if (p.size() > kMaxBreakpoints)
    Fail("transfer_function.Points", std::to_string(p.size()) + " breakpoints exceed " + std::to_string(kMaxBreakpoints));
  return p;
}

// Appends the resampled colours of segment a -> b on s in (s0, s1]: pieces are bisected until linear
// RGB interpolation matches the colour space within kColourTol at 1/4, 1/2 and 3/4 (hue sextant
// kinks, gamut clamps).
void ResamplePiece(const Knot& a, const Knot& b, const std::string& space, double s0, double s1,
                   const Rgb& c0, const Rgb& c1, int depth, std::vector<Knot>& out) {
  constexpr double kColourTol = 2e-4;
  Rgb cm = InterpolateColour(space, a.v, b.v, 0.5 * (s0 + s1));
  double err = 0.0;
  if (depth < 12) {
    for (double f : {0.25, 0.5, 0.75}) {
      Rgb c = f == 0.5 ? cm : InterpolateColour(space, a.v, b.v, s0 + f * (s1 - s0));
      for (int k = 0; k < 3; ++k) err = std::max(err, std::fabs(c[k] - ((1 - f) * c0[k] + f * c1[k])));
    }
  }
  if (err > kColourTol) {
    ResamplePiece(a, b, space, s0, 0.5 * (s0 + s1), c0, cm, depth + 1, out);
    ResamplePiece(a, b, space, 0.5 * (s0 + s1), s1, cm, c1, depth + 1, out);
    return;
  }
  double x = s1 == 1.0 ? b.x : ToFloat(a.x + s1 * (b.x - a.x));
  if (x > out.back().x) out.push_back({x, c1});
}

// Non-RGB spaces: each knot segment resampled (1024 pieces in all, in proportion to width, then
// bisected where needed) so the kernels interpolate plain RGB. Knot colours come from the
// interpolation itself, as in VTK: a Lab round trip moves them slightly and the diverging hue
// adjustment can make the two sides of a knot differ (kept as a step, like zero-width segments).
std::vector<Knot> ResampleColour(const std::vector<Knot>& k, const std::string& space) {
  if (space == "RGB" || k.size() == 1) return k;
  double width = k.back().x - k.front().x;
  std::vector<Knot> out;
  for (size_t i = 0; i + 1 < k.size(); ++i) {
    double w = k[i + 1].x - k[i].x;
    if (!(w > 0.0)) continue;
    Rgb c0 = InterpolateColour(space, k[i].v, k[i + 1].v, 0.0);
    if (out.empty() || out.back().x != k[i].x || out.back().v != c0) out.push_back({k[i].x, c0});
    int n = std::max(1, static_cast<int>(std::ceil(kColourPieces * w / width)));
    for (int j = 0; j < n; ++j) {
      double s0 = static_cast<double>(j) / n, s1 = static_cast<double>(j + 1) / n;
      Rgb c1 = InterpolateColour(space, k[i].v, k[i + 1].v, s1);
      ResamplePiece(k[i], k[i + 1], space, s0, s1, c0, c1, 0, out);
      c0 = c1;
    }
  }
  return out;
}

// Float breakpoint arrays; runs of equal x shrink to their first and last point (a step).
void StoreTable(const std::vector<Point>& p, std::vector<float>& xs, std::vector<float>& ys) {
  for (size_t i = 0; i < p.size(); ++i) {
    bool runInterior = i > 0 && i + 1 < p.size() && p[i - 1].x == p[i].x && p[i + 1].x == p[i].x;
    bool repeat = !xs.empty() && xs.back() == static_cast<float>(p[i].x) && ys.back() == static_cast<float>(p[i].y);
    if (runInterior || repeat) continue;
    xs.push_back(static_cast<float>(p[i].x));
    ys.push_back(static_cast<float>(p[i].y));
  }
}

// `given` (the key `key`) or else the field's range [fieldLo, fieldHi].
std::array<double, 2> DataRange(const std::optional<std::array<double, 2>>& given, const char* key, double fieldLo,
                                double fieldHi) {
  std::array<double, 2> r;
  if (given) {
    r = *given;
    if (!(std::isfinite(r[0]) && std::isfinite(r[1]) && r[0] < r[1]))
      Fail(key, "[" + Num(r[0]) + ", " + Num(r[1]) + "] is not an increasing finite range");
  } else {
    if (!std::isfinite(fieldLo) || !std::isfinite(fieldHi))
      throw DataError("transfer_function: field range [" + Num(fieldLo) + ", " + Num(fieldHi) + "] is not finite");
    r = {std::min(fieldLo, fieldHi), std::max(fieldLo, fieldHi)};
    // A constant field: widen upwards (as ParaView) so the value sits at the first control point.
    if (r[1] == r[0]) r[1] = r[0] + 1e-5 * std::max(1.0, std::fabs(r[0]));
  }
  float flo = static_cast<float>(r[0]), fhi = static_cast<float>(r[1]);
  if (!std::isfinite(flo) || !std::isfinite(fhi))
    throw DataError("transfer_function: range [" + Num(r[0]) + ", " + Num(r[1]) + "] exceeds float");
  if (fhi <= flo) r[1] = std::nextafter(flo, std::numeric_limits<float>::infinity());  // float tables
  return r;
}

}  // namespace

TransferFunctionSpec ParseTransferFunction(const nlohmann::json& tf, const std::string& sceneDir) {
  if (!tf.is_object()) Fail("transfer_function", "expected an object");
  static const char* const kKeys[] = {"RGBPoints", "Points", "range", "unit_distance",
                                      "opacity_semantics", "preset", "ColorSpace",
                                      "color_range", "NanColor", "nan"};
  for (const auto& [key, value] : tf.items())
    if (std::find(std::begin(kKeys), std::end(kKeys), key) == std::end(kKeys))
      Fail("transfer_function", "unknown key '" + key + "'");

  TransferFunctionSpec spec;
  Json preset = tf.contains("preset") ? LoadPreset(tf["preset"], sceneDir) : Json::object();
  std::string presetName;
  if (tf.contains("preset"))
    presetName = "transfer_function.preset('" +
                 (tf["preset"].is_string() ? tf["preset"].get<std::string>() : preset.value("Name", std::string())) + "').";
  // Scene keys override the preset's.
  auto pick = [&](const char* key, std::string& name) -> const Json* {
    if (tf.contains(key)) { name = std::string("transfer_function.") + key; return &tf[key]; }
    if (preset.contains(key)) { name = presetName + key; return &preset[key]; }
    return nullptr;
  };
  std::string name;
  if (const Json* j = pick("RGBPoints", name)) spec.rgbPoints = ParseRgbPoints(*j, name);
  else Fail("transfer_function", "missing RGBPoints");
  if (const Json* j = pick("Points", name)) spec.points = ParseOpacityPoints(*j, name);
  if (const Json* j = pick("ColorSpace", name)) spec.colorSpace = ParseColorSpace(*j, name);
  if (const Json* j = pick("NanColor", name)) spec.nanColor = ParseRgb(*j, name);
  if (tf.contains("nan")) {
    const Json& m = tf["nan"];
    const std::string v = m.is_string() ? m.get<std::string>() : "";
    if (v == "error") spec.nan = NanMode::kError;
    else if (v == "transparent") spec.nan = NanMode::kTransparent;
    else if (v == "color") spec.nan = NanMode::kColor;
    else Fail("transfer_function.nan", "expected \"error\", \"transparent\" or \"color\"");
  }

  for (const char* key : {"range", "color_range"}) {
    if (!tf.contains(key)) continue;
    const std::string at = std::string("transfer_function.") + key;
    const Json& r = tf[key];
    if (!r.is_array() || r.size() != 2 || !r[0].is_number() || !r[1].is_number()) Fail(at, "expected [lo, hi]");
    double lo = r[0].get<double>(), hi = r[1].get<double>();
    if (!(std::isfinite(lo) && std::isfinite(hi) && lo < hi))
      Fail(at, "[" + Num(lo) + ", " + Num(hi) + "] needs finite lo < hi");
    (std::string(key) == "range" ? spec.range : spec.colorRange) = std::array<double, 2>{lo, hi};
  }
  if (tf.contains("unit_distance")) {
    const Json& d = tf["unit_distance"];
    if (!d.is_number() || !(d.get<double>() > 0.0) || !std::isfinite(d.get<double>()))
      Fail("transfer_function.unit_distance", "expected a positive finite number");
    spec.unitDistance = d.get<double>();
  }
  if (tf.contains("opacity_semantics")) {
    const Json& s = tf["opacity_semantics"];
    std::string v = s.is_string() ? s.get<std::string>() : "";
    if (v == "opacity") spec.semantics = OpacitySemantics::kOpacity;
    else if (v == "attenuation") spec.semantics = OpacitySemantics::kAttenuation;
    else Fail("transfer_function.opacity_semantics", "expected \"opacity\" or \"attenuation\"");
  }
  return spec;
}

TransferFunction::TransferFunction(const TransferFunctionSpec& spec, double fieldLo, double fieldHi,
                                   std::optional<std::array<double, 2>> colorFieldRange) {
  if (spec.rgbPoints.size() < 4 || spec.rgbPoints.size() % 4 || spec.points.size() % 4)
    Fail("transfer_function", "RGBPoints/Points must hold quadruples");
  if (!(spec.unitDistance > 0.0) || !std::isfinite(spec.unitDistance))
    Fail("transfer_function.unit_distance", "expected a positive finite number");
  range_ = DataRange(spec.range, "transfer_function.range", fieldLo, fieldHi);
  nanColour_ = spec.nanColor;
  nan_ = spec.nan;
  colourRange_ = colorFieldRange ? DataRange(spec.colorRange, "transfer_function.color_range", (*colorFieldRange)[0],
                                             (*colorFieldRange)[1])
                                 : range_;

  std::vector<Point> tau = RefinedTau(OpacityKnots(spec.points, range_[0], range_[1]), spec);
  StoreTable(tau, tables_.tauS, tables_.tauV);

  std::vector<Knot> col = ResampleColour(ColourKnots(spec.rgbPoints, colourRange_[0], colourRange_[1]), spec.colorSpace);
  for (size_t i = 0; i < col.size(); ++i) {
    bool runInterior = i > 0 && i + 1 < col.size() && col[i - 1].x == col[i].x && col[i + 1].x == col[i].x;
    if (runInterior) continue;
    tables_.colS.push_back(static_cast<float>(col[i].x));
    for (double c : col[i].v) tables_.colRGB.push_back(static_cast<float>(c));
  }

  BuildSupport();
  tables_.tauGrid = MakeSegmentGrid(tables_.tauS);
  tables_.colGrid = MakeSegmentGrid(tables_.colS);

  // Sparse table, n entries per row (the tail of row k past n - 2^k is unused): row k, entry i =
  // max tauV[i .. i + 2^k - 1].
  const size_t n = tables_.tauV.size();
  std::vector<float>& sparse = tables_.tauMaxSparse;
  sparse = tables_.tauV;
  for (size_t w = 2, row = 1; w <= n; w *= 2, ++row) {
    sparse.resize((row + 1) * n, 0.0f);
    for (size_t i = 0; i + w <= n; ++i) sparse[row * n + i] = std::max(sparse[(row - 1) * n + i], sparse[(row - 1) * n + i + w / 2]);
  }
}

namespace {

// The grid of `cells` cells, or none when a cell would hold more than 255 interior breakpoints.
std::optional<SegmentGrid> CountingGrid(const std::vector<float>& xs, int cells) {
  SegmentGrid g;
  const int n = static_cast<int>(xs.size());
  g.lo = xs.front();
  const double span = double(xs.back()) - double(xs.front());
  g.invH = span > 0 ? static_cast<float>(cells / span) : 0.0f;
  device::Breakpoints b{xs.data(), n, nullptr, cells, g.lo, g.invH};
  std::vector<int32_t> inCell(size_t(cells), 0);
  for (int j = 1; j + 1 < n; ++j)
    if (++inCell[size_t(device::GridCell(b, xs[size_t(j)]))] > 255) return std::nullopt;
  g.cells.resize(size_t(cells));
  for (int k = 0, below = 0; k < cells; below += inCell[size_t(k)], ++k)
    g.cells[size_t(k)] = int32_t(uint32_t(below) | (uint32_t(inCell[size_t(k)]) << 24));
  return g;
}

}  // namespace

SegmentGrid MakeSegmentGrid(const std::vector<float>& xs) {
  const int n = static_cast<int>(xs.size());
  if (n < 2 || n - 2 > PBVR_GRID_BASE_MASK) return {};
  // Fine enough that most cells hold no breakpoint; finer where clusters overfill a cell.
  for (int cells = std::clamp(64 * n, 64, 1 << 16); cells <= (1 << 20); cells *= 4)
    if (auto g = CountingGrid(xs, cells)) return *g;
  return {};
}

namespace {

// tauS with its counting grid: lookups as exact as the binary search, in fewer steps.
device::Breakpoints TauBreakpoints(const TransferTables& t) {
  device::Breakpoints b = device::PlainBreakpoints(t.tauS.data(), static_cast<int>(t.tauS.size()));
  b.grid = t.tauGrid.cells.data();
  b.cells = static_cast<int>(t.tauGrid.cells.size());
  b.lo = t.tauGrid.lo;
  b.invH = t.tauGrid.invH;
  return b;
}

}  // namespace

double TransferFunction::MinTau(double lo, double hi) const {
  if (std::isnan(lo) || std::isnan(hi)) return *std::min_element(tables_.tauV.begin(), tables_.tauV.end());
  if (lo > hi) std::swap(lo, hi);
  const device::Breakpoints b = TauBreakpoints(tables_);
  double m = std::min(Tau(lo), Tau(hi));
  const int first = device::BreakpointBoundIn(b, static_cast<float>(lo), 0);  // lower bound
  const int last = device::BreakpointBoundIn(b, static_cast<float>(hi), 1);   // upper bound
  for (int i = first; i < last; ++i) m = std::min<double>(m, tables_.tauV[size_t(i)]);
  return m;
}

void TransferFunction::BuildSupport() {
  const std::vector<float>& xs = tables_.tauS;
  const std::vector<float>& ys = tables_.tauV;
  const size_t n = xs.size();
  auto add = [&](float a, float b) {
    if (!support_.empty() && a <= support_.back()[1]) support_.back()[1] = std::max(support_.back()[1], b);
    else support_.push_back({a, b});
  };
  if (ys.front() > 0) add(-INFINITY, xs.front());
  for (size_t i = 0; i + 1 < n; ++i)
    if (ys[i] > 0 || ys[i + 1] > 0) add(xs[i], xs[i + 1]);
  if (ys.back() > 0) add(xs.back(), INFINITY);
}

double TransferFunction::Tau(double s) const {
  const TransferTables& t = tables_;
  return device::PiecewiseLinearAt(TauBreakpoints(tables_), t.tauV.data(), 1, 0, static_cast<float>(s));
}

std::array<double, 3> TransferFunction::Colour(double s) const {
  const TransferTables& t = tables_;
  std::array<double, 3> c;
  for (int k = 0; k < 3; ++k)
    c[k] = device::PiecewiseLinear(t.colS.data(), t.colRGB.data(), static_cast<int>(t.colS.size()), 3, k,
                                   static_cast<float>(s));
  return c;
}

// Supremum of tau~ over the closed [lo, hi]: the end values and every breakpoint in [lo, hi]; at a
// step exactly on an end both one-sided values count (conservative for culling). NaN: global max.
double TransferFunction::MaxTau(double lo, double hi) const {
  const TransferTables& t = tables_;
  if (std::isnan(lo) || std::isnan(hi)) return *std::max_element(t.tauV.begin(), t.tauV.end());
  if (lo > hi) std::swap(lo, hi);
  return device::MaxTauOverAt(TauBreakpoints(tables_), t.tauV.data(), t.tauMaxSparse.data(), static_cast<float>(lo),
                              static_cast<float>(hi));
}

}  // namespace pbvr
