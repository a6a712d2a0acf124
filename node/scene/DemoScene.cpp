#include "node/scene/DemoScene.h"

#include <algorithm>
#include <cmath>

namespace pbvr {
namespace {

constexpr int kNr = 10, kNt = 72, kNz = 24;
constexpr double kR0 = 0.35, kR1 = 1.0, kH = 1.6;

double DemoField(double x, double y, double z) {
  const double r = std::hypot(x, y), t = std::atan2(y, x);
  const double swirl = std::cos(3.0 * t + 4.0 * z) * std::exp(-8.0 * (r - 0.7) * (r - 0.7));
  const double ring = std::exp(-40.0 * ((r - 0.55) * (r - 0.55) + (z - 0.2) * (z - 0.2)));
  return 0.5 + 0.35 * swirl + 0.6 * ring;
}

int PointIndex(int i, int j, int k) { return (k * kNt + (j % kNt)) * (kNr + 1) + i; }

void AddCell(MeshPartition& m, uint8_t kind, std::initializer_list<int> nodes) {
  m.kinds.push_back(kind);
  m.connectivity.insert(m.connectivity.end(), nodes);
  m.offsets.push_back(static_cast<int64_t>(m.connectivity.size()));
}

// The hex (i,j,k) with VTK corner order, split by angular sector: hexes, 2 wedges, or 6 tets.
void AddSector(MeshPartition& m, int i, int j, int k) {
  const int a = PointIndex(i, j, k), b = PointIndex(i + 1, j, k), c = PointIndex(i + 1, j + 1, k),
            d = PointIndex(i, j + 1, k), e = PointIndex(i, j, k + 1), f = PointIndex(i + 1, j, k + 1),
            g = PointIndex(i + 1, j + 1, k + 1), h = PointIndex(i, j + 1, k + 1);
  switch (j % 3) {
    case 0: AddCell(m, kHexahedron, {a, b, c, d, e, f, g, h}); break;
    case 1:
      AddCell(m, kWedge, {a, b, c, e, f, g});
      AddCell(m, kWedge, {a, c, d, e, g, h});
      break;
    default:
      for (auto t : {std::array{a, b, c, g}, std::array{a, c, d, g}, std::array{a, d, h, g},
                     std::array{a, h, e, g}, std::array{a, e, f, g}, std::array{a, f, b, g}})
        AddCell(m, kTetra, {t[0], t[1], t[2], t[3]});
  }
}

}  // namespace

MeshPartition MakeDemoMesh() {
  MeshPartition m;
  for (int k = 0; k <= kNz; ++k)
    for (int j = 0; j < kNt; ++j)
      for (int i = 0; i <= kNr; ++i) {
        const double r = kR0 + (kR1 - kR0) * i / kNr, t = 2.0 * M_PI * j / kNt, z = kH * k / kNz - 0.5 * kH;
        const double x = r * std::cos(t), y = r * std::sin(t);
        m.points.insert(m.points.end(), {float(x), float(y), float(z)});
        m.scalars.push_back(float(DemoField(x, y, z)));
        m.fieldValues.push_back(double(m.scalars.back()));
      }
  for (int k = 0; k < kNz; ++k)
    for (int j = 0; j < kNt; ++j)
      for (int i = 0; i < kNr; ++i) AddSector(m, i, j, k);
  for (int64_t c = 0; c < m.CellCount(); ++c) m.globalCellIds.push_back(uint64_t(c));
  m.bounds = {-kR1, kR1, -kR1, kR1, -0.5 * kH, 0.5 * kH};
  auto [lo, hi] = std::minmax_element(m.scalars.begin(), m.scalars.end());
  m.scalarRange = {*lo, *hi};
  return m;
}

Scene MakeDemoScene() {
  Scene s;
  s.meshPath = "<built-in demo mesh>";
  s.field = {"demo", ""};
  s.width = s.height = 512;
  s.background = {0.02, 0.02, 0.05};
  CameraSpec cam;
  cam.position = {2.6, -3.4, 2.4};
  cam.focalPoint = {0, 0, 0};
  cam.viewUp = {0, 0, 1};
  cam.viewAngle = 30;
  s.camera = cam;
  TransferFunctionSpec& tf = s.transferFunction;
  tf.rgbPoints = {0.0, 0.23, 0.30, 0.75, 0.5, 0.87, 0.87, 0.87, 1.0, 0.71, 0.02, 0.15};
  tf.points = {0.0, 0.0, 0.5, 0.0, 0.45, 0.0, 0.5, 0.0, 0.6, 0.35, 0.5, 0.0,
               0.75, 0.05, 0.5, 0.0, 1.0, 0.9, 0.5, 0.0};
  tf.unitDistance = 0.1;
  s.render.passes = 64;
  return s;
}

}  // namespace pbvr
