// Multivariate transfer functions end to end (pbvr render): the colour from a second array
// ("color_field"), the opacity from "field". A homogeneous slab (opacity field constant) whose colour
// field varies linearly across the image and along the rays, seen in parallel projection: each
// pixel's expectation is the closed form of the emission-absorption integral with a colour linear
// in the depth t,
//   I = A (1 - e^{-tau L}) + B (1 - e^{-tau L} (1 + tau L)) / tau + bg e^{-tau L},  c(t) = A + B t,
// (the footprint average of a colour linear across the pixel is its centre's). Tolerances come from
// the predicted noise of independent passes; the false-alarm rate of each test is 1e-3 in all
// (5e-4 for the per-pixel z tests, 5e-4 for the 12 column-quarter means, each split over its
// comparisons by Bonferroni); 6 cases, 6e-3 for the suite. Seeds from $PBVR_TEST_SEED (StatTest.h).
// Power: back-to-front compositing (the colour ramp along the rays reversed) is more than 2 z away
// in some column quarter. Also: a colour field equal to the opacity field gives the bytes of no
// colour field, and the reference ray caster renders the same model.
#include <gtest/gtest.h>

#include <vtkCellData.h>
#include <vtkDoubleArray.h>
#include <vtkPointData.h>

#include <cmath>
#include <string>
#include <tuple>

#include "tests/RenderHarness.h"
#include "tests/StatTest.h"
#include "tests/TestMeshes.h"

namespace pbvr::test {
namespace {

constexpr int kW = 48, kH = 48;
const Vec3 kLo{-2, -2, -0.5}, kHi{2, 2, 0.5};
constexpr double kL = 1.0;
constexpr double kFalseAlarm = 1e-3;
// The colour field g = kG0 + kGx x + kGz z over the slab; the colour map is linear in g on [0, 1].
constexpr double kG0 = 0.5, kGx = 0.2, kGz = 0.3;
const std::array<double, 3> kC0{0.0, 0.2, 1.0}, kC1{1.0, 0.6, 0.0}, kBg{0.1, 0.1, 0.1};

CameraModel SlabCamera() {
  CameraModel cam;
  cam.position = {0, 0, 5};
  cam.parallel = true;
  cam.parallelScale = 1.0;  // view [-1, 1]^2 inside the slab's [-2, 2]^2
  return cam;
}

double LinearG(double x, double z) { return kG0 + kGx * x + kGz * z; }

// Adds cell array `name`: the linear colour field at each cell's centroid (constant per cell).
void AddCentroidCellField(vtkUnstructuredGrid* grid, const std::string& name) {
  vtkNew<vtkDoubleArray> a;
  a->SetName(name.c_str());
  a->SetNumberOfTuples(grid->GetNumberOfCells());
  for (vtkIdType c = 0; c < grid->GetNumberOfCells(); ++c) {
    vtkCell* cell = grid->GetCell(c);
    double x[3] = {0, 0, 0}, p[3];
    for (vtkIdType i = 0; i < cell->GetNumberOfPoints(); ++i) {
      grid->GetPoint(cell->GetPointId(i), p);
      for (int k = 0; k < 3; ++k) x[k] += p[k] / cell->GetNumberOfPoints();
    }
    a->SetValue(c, LinearG(x[0], x[2]));
  }
  grid->GetCellData()->AddArray(a);
}

nlohmann::json ColourScene(double alpha, int passes, int seed) {
  nlohmann::json scene = {
      {"mesh", "slab.vtu"},
      {"field", "f"},
      {"color_field", "g"},
      {"image", {{"width", kW}, {"height", kH}, {"background", kBg}}},
      {"camera", SlabCamera().ToJson()},
      {"transfer_function",
       {{"RGBPoints", {0, kC0[0], kC0[1], kC0[2], 1, kC1[0], kC1[1], kC1[2]}},
        {"Points", {0, alpha, 0.5, 0, 1, alpha, 0.5, 0}},
        {"range", {0, 2}},
        {"color_range", {0, 1}},
        {"unit_distance", 1.0}}},
      {"render", {{"passes", passes}, {"seed", int(TestSeed(uint32_t(seed)) & 0x7FFFFFFFu)}, {"pass_sampling", "independent"}}}};
  return scene;
}

struct PixelModel {
  std::array<double, 3> mean, var;  // expectation and per-pass variance of each channel
};

// Pixel at x: c(t) = A + B t along the ray (t from the front face z = 0.5, z = 0.5 - t).
// reversed: the rays composited back to front (a wrong model, for the test's power).
PixelModel PointColourPixel(double x, double tau, bool reversed = false) {
  const double E = std::exp(-tau * kL), opaque = 1 - E;
  const double m1 = (1 - E * (1 + tau * kL)) / tau;                                 // int t tau e^{-tau t}
  const double m2 = (2 - E * (2 + 2 * tau * kL + tau * tau * kL * kL)) / (tau * tau);  // int t^2 tau e^{-tau t}
  const double q = 1.0 / 1023.0;  // 10-bit dithered colour: extra variance <= q^2 / 4 per hit
  PixelModel m;
  for (int k = 0; k < 3; ++k) {
    const double slope = kC1[k] - kC0[k];
    const double A = kC0[k] + slope * LinearG(x, reversed ? -0.5 : 0.5), B = (reversed ? slope : -slope) * kGz;
    m.mean[k] = A * opaque + B * m1 + kBg[k] * E;
    const double second = A * A * opaque + 2 * A * B * m1 + B * B * m2 + kBg[k] * kBg[k] * E;
    // across the footprint (pixel width h) the colour varies by slope kGx h: its variance is added
    const double h = 2.0 / kH, across = slope * kGx * h;
    m.var[k] = second - m.mean[k] * m.mean[k] + opaque * (across * across / 12 + q * q / 4);
  }
  return m;
}

// Two cells deep (z in [0, 0.5] and [-0.5, 0]), colour constant per cell: the cell centroids' g.
PixelModel CellColourPixel(double xCentroid, double tau, bool reversed = false) {
  const double half = std::exp(-tau * kL / 2), q = 1.0 / 1023.0;
  PixelModel m;
  for (int k = 0; k < 3; ++k) {
    const double slope = kC1[k] - kC0[k];
    const double top = kC0[k] + slope * LinearG(xCentroid, reversed ? -0.25 : 0.25),
                 bottom = kC0[k] + slope * LinearG(xCentroid, reversed ? 0.25 : -0.25);
    const double pTop = 1 - half, pBottom = half * (1 - half), pBg = half * half;
    m.mean[k] = top * pTop + bottom * pBottom + kBg[k] * pBg;
    const double second = top * top * pTop + bottom * bottom * pBottom + kBg[k] * kBg[k] * pBg;
    m.var[k] = second - m.mean[k] * m.mean[k] + (1 - pBg) * q * q / 4;
  }
  return m;
}

using ColourParam = std::tuple<CubeSplit, bool /*cell-data colour*/, bool /*cell-data opacity*/>;
class ColourFieldSlab : public ::testing::TestWithParam<ColourParam> {};

TEST_P(ColourFieldSlab, PixelsMatchTheClosedForm) {
  const auto [split, cellColour, cellOpacity] = GetParam();
  const double alpha = 0.5, tau = -std::log1p(-alpha);
  const int passes = 256;
  const std::string dir = MakeTempDir("colourfield");
  // 4 x 4 x 2 cubes of 1 x 1 x 0.5: cell columns meet at x = -1, 0, 1 (pixel columns 0, 24, 48)
  auto grid = MakeBoxMesh(Box{kLo, kHi}, 4, 4, 2, split);
  if (cellOpacity) {
    vtkNew<vtkDoubleArray> f;
    f->SetName("f");
    f->SetNumberOfTuples(grid->GetNumberOfCells());
    f->Fill(1.0);
    grid->GetCellData()->AddArray(f);
  } else {
    AddLinearPointField(grid, "f", 1.0, {0, 0, 0});
  }
  if (cellColour) AddCentroidCellField(grid, "g");
  else AddLinearPointField(grid, "g", kG0, {kGx, 0, kGz});
  WriteMesh(grid, dir + "/slab.vtu");
  const RunResult r = RenderScene(dir, ColourScene(alpha, passes, 7100 + 10 * int(split) + 2 * cellColour + cellOpacity),
                                  "out.exr");
  ASSERT_EQ(r.exitCode, 0) << r.command << "\n" << r.err;
  const Image img = ReadImage(dir + "/out.exr");
  ASSERT_EQ(img.width, kW);

  const CameraModel cam = SlabCamera();
  std::vector<int> pixels;
  std::vector<PixelModel> model, wrong;
  for (int j = 0; j < kH; ++j)
    for (int i = 0; i < kW; ++i) {
      const Ray ray = PixelRay(cam, kW, kH, i, j);
      const double x = ray.origin[0];
      if (cellColour) {
        // pixels whose footprint lies in one cell column; with tets, wedges the centroids differ
        // per sub-cell, so only hexes are modelled cell by cell
        if (std::fabs(x - std::round(x)) < 1.5 * 2.0 / kW) continue;
        model.push_back(CellColourPixel(std::floor(x) + 0.5, tau));
        wrong.push_back(CellColourPixel(std::floor(x) + 0.5, tau, true));
      } else {
        model.push_back(PointColourPixel(x, tau));
        wrong.push_back(PointColourPixel(x, tau, true));
      }
      pixels.push_back(j * kW + i);
    }
  ASSERT_GT(pixels.size(), size_t(kW * kH / 2));

  // Per pixel and channel.
  const double zPixel = BonferroniZ(kFalseAlarm / 2, int(3 * pixels.size()));
  int bad = 0;
  for (size_t n = 0; n < pixels.size(); ++n)
    for (int k = 0; k < 3; ++k) {
      const double v = img.At(pixels[n] % kW, pixels[n] / kW, k), sd = std::sqrt(model[n].var[k] / passes);
      if (std::fabs(v - model[n].mean[k]) > zPixel * sd + 1e-6 && ++bad <= 5)
        ADD_FAILURE() << "pixel (" << pixels[n] % kW << ", " << pixels[n] / kW << ") channel " << k << ": " << v
                      << ", expected " << model[n].mean[k] << " +- " << zPixel * sd;
    }
  EXPECT_EQ(bad, 0);
  // Mean residual per quarter of the image's columns (the colour ramps across x, so a wrong slope or
  // offset cannot cancel) and channel: 12 comparisons.
  const double zBin = BonferroniZ(kFalseAlarm / 2, 12);
  double power = 0;  // the largest |wrong model - model| in SE over the bins
  for (int b = 0; b < 4; ++b)
    for (int k = 0; k < 3; ++k) {
      double sum = 0, var = 0, wrongSum = 0;
      int count = 0;
      for (size_t n = 0; n < pixels.size(); ++n) {
        if ((pixels[n] % kW) * 4 / kW != b) continue;
        sum += img.At(pixels[n] % kW, pixels[n] / kW, k) - model[n].mean[k];
        wrongSum += wrong[n].mean[k] - model[n].mean[k];
        var += model[n].var[k] / passes;
        ++count;
      }
      ASSERT_GT(count, 0);
      const double mean = sum / count, se = std::sqrt(var) / count;
      power = std::max(power, std::fabs(wrongSum / count) / se);
      EXPECT_LE(std::fabs(mean), zBin * se + 1e-6) << "columns quarter " << b << " channel " << k << ": mean residual "
                                                   << mean << ", se " << se;
    }
  RecordProperty("power_back_to_front", std::to_string(power));
  EXPECT_GT(power, 2 * zBin) << "the bins cannot tell back-to-front compositing from the model";
}

INSTANTIATE_TEST_SUITE_P(Kinds, ColourFieldSlab,
                         ::testing::Values(ColourParam{CubeSplit::kHex, false, false},
                                           ColourParam{CubeSplit::kSixTets, false, false},
                                           ColourParam{CubeSplit::kTwoWedges, false, true},
                                           ColourParam{CubeSplit::kSixTets, false, true},
                                           ColourParam{CubeSplit::kHex, true, false},
                                           ColourParam{CubeSplit::kHex, true, true}));

// The colour field = the opacity field (the same array, its own range = the field's): the colour-field
// program computes the same colour value, so the image is the same bytes as without color_field.
TEST(ColourField, SameArrayGivesTheSameBytes) {
  const std::string dir = MakeTempDir("colourfield_same");
  auto grid = MakeBoxMesh(Box{kLo, kHi}, 4, 4, 2, CubeSplit::kMixed);
  AddLinearPointField(grid, "f", 0.5, {0.1, 0.2, 0.3});
  WriteMesh(grid, dir + "/slab.vtu");
  nlohmann::json scene = ColourScene(0.5, 8, 3);
  scene["transfer_function"].erase("color_range");
  scene["transfer_function"].erase("range");
  scene["render"].erase("pass_sampling");
  scene["color_field"] = "f";
  ASSERT_EQ(RenderScene(dir, scene, "colour.png").exitCode, 0);
  scene.erase("color_field");
  ASSERT_EQ(RenderScene(dir, scene, "plain.png").exitCode, 0);
  EXPECT_EQ(ReadBytes(dir + "/colour.png"), ReadBytes(dir + "/plain.png"));
}

// pbvr raycast renders the colour-field model too: its image of the point-colour slab against the
// same closed form (deterministic: 4 x 4 rays per pixel, the footprint average of a linear colour is
// exact; 1e-5 covers the integration tolerance and float tables).
TEST(ColourField, RaycasterMatchesTheClosedForm) {
  const std::string dir = MakeTempDir("colourfield_raycast");
  auto grid = MakeBoxMesh(Box{kLo, kHi}, 4, 4, 2, CubeSplit::kSixTets);
  AddLinearPointField(grid, "f", 1.0, {0, 0, 0});
  AddLinearPointField(grid, "g", kG0, {kGx, 0, kGz});
  WriteMesh(grid, dir + "/slab.vtu");
  WriteJson(ColourScene(0.5, 1, 1), dir + "/scene.json");
  const RunResult r = RunPbvr({"raycast", dir + "/scene.json", "-o", dir + "/ref.exr", "--rays-per-pixel", "4"});
  ASSERT_EQ(r.exitCode, 0) << r.err;
  const Image img = ReadImage(dir + "/ref.exr");
  const double tau = -std::log1p(-0.5);
  const CameraModel cam = SlabCamera();
  for (int j = 0; j < kH; j += 5)
    for (int i = 0; i < kW; i += 3) {
      const PixelModel m = PointColourPixel(PixelRay(cam, kW, kH, i, j).origin[0], tau);
      for (int k = 0; k < 3; ++k) EXPECT_NEAR(img.At(i, j, k), m.mean[k], 1e-5) << i << ", " << j << " channel " << k;
    }
}

// Any rank count gives the same bytes: a colour field in cell data with the opacity in point data,
// as a 2-piece .pvtu (read by pieces) and a single .vtu (cut by work) on 2 ranks, against 1 rank.
TEST(ColourField, SameBytesOnTwoRanks) {
  const std::string dir = MakeTempDir("colourfield_mpi");
  auto grid = MakeBoxMesh(Box{kLo, kHi}, 4, 4, 2, CubeSplit::kMixed);
  AddLinearPointField(grid, "f", 0.5, {0.1, 0.1, 0.2});
  AddCentroidCellField(grid, "g");
  WriteMesh(grid, dir + "/slab.vtu");
  WritePvtu(grid, dir + "/slab.pvtu", 2);
  nlohmann::json scene = ColourScene(0.5, 6, 9);
  scene["camera"]["parallel_projection"] = false;
  WriteJson(scene, dir + "/vtu.json");
  scene["mesh"] = "slab.pvtu";
  WriteJson(scene, dir + "/pvtu.json");
  // The first run may build the colour-field program for these options (one PoCL thread per rank;
  // minutes on a loaded machine); the others find it in the kernel cache.
  const RunResult one = RunMpiBinary(PBVR_BINARY, dir, 1, {"render", dir + "/vtu.json", "-o", dir + "/one.png"},
                                     "/dev/null", "", 200);
  ASSERT_EQ(one.exitCode, 0) << one.command << "\n" << one.err;
  for (const char* name : {"vtu", "pvtu"}) {
    const std::string out = dir + "/" + name + "2.png";
    const RunResult r = RunMpiBinary(PBVR_BINARY, dir, 2, {"render", dir + "/" + name + ".json", "-o", out});
    ASSERT_EQ(r.exitCode, 0) << r.command << "\n" << r.err;
    EXPECT_EQ(ReadBytes(out), ReadBytes(dir + "/one.png")) << name;
  }
}

TEST(ColourField, BadKeysAreSceneErrors) {
  const std::string dir = MakeTempDir("colourfield_errors");
  auto grid = MakeBoxMesh(Box{kLo, kHi}, 2, 2, 1, CubeSplit::kHex);
  AddLinearPointField(grid, "f", 1.0, {0, 0, 0});
  WriteMesh(grid, dir + "/slab.vtu");
  nlohmann::json scene = ColourScene(0.5, 1, 1);
  ExpectError(RenderScene(dir, scene, "o.png"), 3, {"'g'"});  // missing array: input data
  scene["color_field"] = 3;
  ExpectError(RenderScene(dir, scene, "o.png"), 2, {"color_field"});
  scene.erase("color_field");
  scene["color_component"] = 0;
  ExpectError(RenderScene(dir, scene, "o.png"), 2, {"color_component", "color_field"});
  scene = ColourScene(0.5, 1, 1);
  scene["color_field"] = "f";
  scene["render"]["subdivide"] = 1;
  ExpectError(RenderScene(dir, scene, "o.png"), 2, {"subdivide", "color_field"});
}

}  // namespace
}  // namespace pbvr::test
