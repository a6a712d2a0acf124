// End-to-end command-line contract: determinism, pass independence, output formats, orientation,
// error handling (exit codes, one-line messages naming the culprit), info and demo.
#include <gtest/gtest.h>

#include <sys/stat.h>

#include <array>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <regex>
#include <set>

#include <vtkDataArray.h>
#include <vtkPointData.h>

#include "tests/RenderHarness.h"
#include "tests/TestMeshes.h"

namespace pbvr::test {
namespace {

constexpr int kW = 48, kH = 48;

// A small scene with structure: linear field through a slab, varying colour, moderate opacity
// (a box of nx x ny x nz cubes of six tets each).
std::string MakeStandardDir(const std::string& tag, nlohmann::json& scene, std::array<int, 3> cubes = {3, 3, 2},
                            int width = kW, int height = kH) {
  const std::string dir = MakeTempDir(tag);
  auto grid = MakeBoxMesh(Box{{-0.8, -0.8, -0.5}, {0.8, 0.8, 0.5}}, cubes[0], cubes[1], cubes[2], CubeSplit::kSixTets);
  AddLinearPointField(grid, "f", 0.0, {0.5, 0.3, 1.0});
  WriteMesh(grid, dir + "/mesh.vtu");
  CameraModel cam;
  cam.position = {0.3, 0.2, 5};
  cam.focalPoint = {0, 0, 0};
  cam.viewAngle = 30;
  scene = StandardScene("mesh.vtu", width, height, cam);
  return dir;
}

double MaxAbsDiff(const Image& a, const Image& b) {
  double m = 0;
  for (size_t k = 0; k < a.px.size(); ++k) m = std::max(m, std::abs(a.px[k] - b.px[k]));
  return m;
}

// ---------------------------------------------------------------------------------------------
TEST(CliDeterminism, SameSeedByteIdenticalAcrossThreadCounts) {
  nlohmann::json scene;
  const std::string dir = MakeStandardDir("determ", scene);
  WriteJson(scene, dir + "/scene.json");
  const std::string sc = dir + "/scene.json";
  for (const std::string ext : {"exr", "png"}) {
    const std::string a = dir + "/t1." + ext, b = dir + "/t2." + ext;
    RunResult r1 = RunPbvr({"render", sc, "-o", a}, {{"POCL_MAX_PTHREAD_COUNT", "1"}});
    ASSERT_EQ(r1.exitCode, 0) << r1.command << "\n" << r1.err;
    RunResult r2 = RunPbvr({"render", sc, "-o", b}, {{"POCL_MAX_PTHREAD_COUNT", "2"}});
    ASSERT_EQ(r2.exitCode, 0) << r2.command << "\n" << r2.err;
    const std::string ba = ReadBytes(a), bb = ReadBytes(b);
    EXPECT_FALSE(ba.empty());
    const bool samePixels = MaxAbsDiff(ReadImage(a), ReadImage(b)) == 0.0;
    EXPECT_TRUE(samePixels) << ext << " pixels differ between POCL_MAX_PTHREAD_COUNT=1 and =2";
    EXPECT_TRUE(ba == bb) << ext << " files differ between POCL_MAX_PTHREAD_COUNT=1 and =2 (" << a << ", " << b
                          << ")" << (samePixels ? ": pixels are equal, so metadata (a timestamp?) differs" : "");
  }
  // a different seed gives a different image
  RunResult r3 = RunPbvr({"render", sc, "-o", dir + "/s2.exr", "--seed", "43"});
  ASSERT_EQ(r3.exitCode, 0) << r3.command << "\n" << r3.err;
  const Image i1 = ReadImage(dir + "/t1.exr"), i3 = ReadImage(dir + "/s2.exr");
  ASSERT_EQ(i1.px.size(), i3.px.size());
  EXPECT_GT(MaxAbsDiff(i1, i3), 0.05) << "--seed 42 and --seed 43 give (nearly) the same image";
  // and the scene's seed is what --seed overrides: --seed 42 reproduces the scene's seed 42
  RunResult r4 = RunPbvr({"render", sc, "-o", dir + "/s42.exr", "--seed", "42"});
  ASSERT_EQ(r4.exitCode, 0) << r4.command << "\n" << r4.err;
  EXPECT_EQ(MaxAbsDiff(i1, ReadImage(dir + "/s42.exr")), 0.0);
}

// The kernel's configuration (PBVR_LANES and PBVR_ITEMS_PER_WORK, chosen per device) changes no
// pixel: 16 lanes and 16 plan entries per work item (this CPU), 8 and 16, and 8 and 1 (a GPU's) give
// the same image for tets, for hexahedra (the per-lane isoparametric path) and for a mesh of mixed
// kinds (batches mixing tets with other cells), with Poisson counts
// (the default) and the hard-core bound, and for tets with eq. 9 rounding and with subdivision. Bad
// values are usage errors.
TEST(CliDeterminism, KernelLanesAndEntriesPerWorkItemChangeNoPixel) {
  const std::string dir = MakeTempDir("lanes");
  for (CubeSplit split : {CubeSplit::kSixTets, CubeSplit::kHex, CubeSplit::kMixed}) {
    auto grid = MakeBoxMesh(Box{{-0.8, -0.8, -0.5}, {0.8, 0.8, 0.5}}, 4, 3, 2, split);
    AddLinearPointField(grid, "f", 0.0, {0.5, 0.3, 1.0});
    const std::string mesh = split == CubeSplit::kHex ? "hex.vtu" : split == CubeSplit::kMixed ? "mixed.vtu" : "tet.vtu";
    WriteMesh(grid, dir + "/" + mesh);
    CameraModel cam;
    cam.position = {0.3, 0.2, 5};
    cam.focalPoint = {0, 0, 0};
    cam.viewAngle = 30;
    std::vector<nlohmann::json> variants(split == CubeSplit::kSixTets ? 4 : 2, StandardScene(mesh, kW, kH, cam));
    variants[1]["render"]["hard_core"] = true;
    if (split == CubeSplit::kSixTets) {
      variants[2]["render"]["count"] = "rounding";
      variants[3]["render"]["subdivide"] = 1;
    }
    for (size_t v = 0; v < variants.size(); ++v) {
      SCOPED_TRACE(mesh + ", variant " + std::to_string(v));
      const std::string sc = dir + "/scene.json";
      WriteJson(variants[v], sc);
      const std::vector<std::pair<std::string, std::string>> configs = {{"16", "16"}, {"8", "16"}, {"8", "1"}};
      std::vector<Image> images;
      for (const auto& [lanes, items] : configs) {
        const std::string out = dir + "/l" + lanes + "i" + items + ".exr";
        RunResult r = RunPbvr({"render", sc, "-o", out, "--passes", "6"},
                              {{"PBVR_KERNEL_LANES", lanes}, {"PBVR_KERNEL_ITEMS", items}});
        ASSERT_EQ(r.exitCode, 0) << r.command << "\n" << r.err;
        images.push_back(ReadImage(out));
      }
      for (size_t c = 1; c < images.size(); ++c) {
        ASSERT_EQ(images[c].px.size(), images[0].px.size());
        EXPECT_EQ(MaxAbsDiff(images[c], images[0]), 0.0) << configs[c].first << " lanes, " << configs[c].second
                                                          << " entries per work item";
      }
      double lit = 0;
      for (size_t k = 0; k < images[0].px.size(); ++k) lit = std::max(lit, std::abs(images[0].px[k] - images[0].px[0]));
      EXPECT_GT(lit, 0.05);  // something was rendered
    }
  }
  RunResult bad = RunPbvr({"render", dir + "/scene.json", "-o", dir + "/x.exr"}, {{"PBVR_KERNEL_LANES", "12"}});
  EXPECT_EQ(bad.exitCode, 2);
  EXPECT_NE(bad.err.find("PBVR_KERNEL_LANES must be one of 8, 16, not '12'"), std::string::npos) << bad.err;
  bad = RunPbvr({"render", dir + "/scene.json", "-o", dir + "/x.exr"}, {{"PBVR_KERNEL_ITEMS", "x"}});
  EXPECT_EQ(bad.exitCode, 2);
  EXPECT_NE(bad.err.find("PBVR_KERNEL_ITEMS must be one of 1, 16, not 'x'"), std::string::npos) << bad.err;
}

// Batches (render.batch_memory_mb) change how often each cell is visited, never a pixel: a batch
// drawing into memory the earlier ones used counts only its own fragments (emptied every 4 batches,
// tagged between: node/device/kernels/FragmentPack.h).
TEST(CliDeterminism, BatchMemoryDoesNotChangeTheImage) {
  nlohmann::json scene;
  const std::string dir = MakeStandardDir("batches", scene, {3, 3, 2}, 256, 256);
  std::vector<Image> images;
  std::vector<uint64_t> visits;
  for (int mb : {64, 1}) {  // 11 passes of 0.5 MB: one batch, then 5 x 2 + 1 (a fill before the 5th)
    scene["render"]["batch_memory_mb"] = mb;
    const std::string sc = dir + "/scene" + std::to_string(mb) + ".json", out = dir + "/b" + std::to_string(mb) + ".exr";
    WriteJson(scene, sc);
    RunResult r = RunPbvr({"render", sc, "-o", out, "--passes", "11", "--timings", dir + "/t.json"});
    ASSERT_EQ(r.exitCode, 0) << r.command << "\n" << r.err;
    images.push_back(ReadImage(out));
    visits.push_back(nlohmann::json::parse(ReadBytes(dir + "/t.json"))["cell_visits"]);
  }
  EXPECT_GE(visits[1], 6 * visits[0]) << "1 MB should cut 11 passes into 6 batches";
  EXPECT_EQ(MaxAbsDiff(images[0], images[1]), 0.0);
}

// Cells far smaller than the image's pixels at a low opacity: most visits have no candidate, and
// the kernel drops them before loading the cell (VisitFilter.h). Dropping must change no pixel: the
// images equal those of one entry per work item, where nothing is dropped. Batches of 2 passes
// (1 MB) start inside a block of passes, and one crosses a block's end (pass 64: tested in both
// blocks); 100 passes in one batch span two blocks (0-63, 64-99), passes 10-139 three.
TEST(CliDeterminism, EmptyVisitsSkippedBeforeLoadingChangeNoPixel) {
  nlohmann::json scene;
  const std::string dir = MakeStandardDir("skip", scene, {24, 24, 16}, 256, 256);
  scene["transfer_function"]["Points"] = {0, 0.002, 0.5, 0, 1, 0.02, 0.5, 0};
  struct Case { const char *passes, *firstPass; int mb; uint64_t skippedShare; };  // at least 1/skippedShare
  for (const Case& cs : {Case{"7", "0", 1, 3}, Case{"7", "59", 1, 3}, Case{"100", "0", 64, 5}, Case{"130", "10", 128, 10}}) {
    SCOPED_TRACE(std::string(cs.passes) + " passes from " + cs.firstPass + " at " + std::to_string(cs.mb) + " MB");
    scene["render"]["batch_memory_mb"] = cs.mb;
    const std::string sc = dir + "/scene.json";
    WriteJson(scene, sc);
    std::vector<Image> images;
    std::vector<nlohmann::json> timings;
    const std::vector<std::pair<std::string, std::string>> configs = {{"16", "16"}, {"8", "16"}, {"16", "1"}};
    for (const auto& [lanes, items] : configs) {
      const std::string out = dir + "/l" + lanes + "i" + items + ".exr", t = dir + "/t" + lanes + items + ".json";
      RunResult r = RunPbvr({"render", sc, "-o", out, "--passes", cs.passes, "--first-pass", cs.firstPass, "--timings", t},
                            {{"PBVR_KERNEL_LANES", lanes}, {"PBVR_KERNEL_ITEMS", items}});
      ASSERT_EQ(r.exitCode, 0) << r.command << "\n" << r.err;
      images.push_back(ReadImage(out));
      timings.push_back(nlohmann::json::parse(ReadBytes(t)));
    }
    const uint64_t visits = timings[0]["cell_visits"], skipped = timings[0]["cell_visits_skipped"];
    for (size_t c = 1; c < configs.size(); ++c) {
      EXPECT_EQ(MaxAbsDiff(images[c], images[0]), 0.0)
          << configs[c].first << " lanes, " << configs[c].second << " entries";
      EXPECT_EQ(timings[c]["cell_visits"].get<uint64_t>(), visits);
    }
    EXPECT_GT(timings[1]["cell_visits_skipped"].get<uint64_t>(), visits / cs.skippedShare);  // 8 lanes at a time
    EXPECT_EQ(timings[2]["cell_visits_skipped"].get<uint64_t>(), 0u);       // one entry per work item: no filter
    EXPECT_GT(skipped, visits / cs.skippedShare) << skipped << " of " << visits << " visits skipped";
    EXPECT_GT(timings[0]["particles"].get<uint64_t>(), 1000u);
  }
}

TEST(CliPasses, TwoPassImageIsAverageOfTheSinglePasses) {
  nlohmann::json scene;
  const std::string dir = MakeStandardDir("passes", scene);
  scene["render"]["opacity"] = "passes";  // each pass as it is (with rays the frame is a ratio, not a mean)
  WriteJson(scene, dir + "/scene.json");
  const std::string sc = dir + "/scene.json";
  RunResult r0 = RunPbvr({"render", sc, "-o", dir + "/p0.exr", "--passes", "1", "--first-pass", "0"});
  ASSERT_EQ(r0.exitCode, 0) << r0.command << "\n" << r0.err;
  RunResult r1 = RunPbvr({"render", sc, "-o", dir + "/p1.exr", "--passes", "1", "--first-pass", "1"});
  ASSERT_EQ(r1.exitCode, 0) << r1.command << "\n" << r1.err;
  RunResult r2 = RunPbvr({"render", sc, "-o", dir + "/p01.exr", "--passes", "2"});
  ASSERT_EQ(r2.exitCode, 0) << r2.command << "\n" << r2.err;
  const Image a = ReadImage(dir + "/p0.exr"), b = ReadImage(dir + "/p1.exr"), ab = ReadImage(dir + "/p01.exr");
  ASSERT_EQ(a.channels, 4);
  ASSERT_EQ(a.px.size(), ab.px.size());
  ASSERT_EQ(b.px.size(), ab.px.size());
  double maxErr = 0;
  size_t differ = 0;
  for (size_t k = 0; k < ab.px.size(); ++k) {
    maxErr = std::max(maxErr, std::abs(ab.px[k] - 0.5 * (a.px[k] + b.px[k])));
    differ += a.px[k] != b.px[k];
  }
  EXPECT_LE(maxErr, 1e-6) << "2-pass image != average of passes 0 and 1";
  EXPECT_GT(differ, ab.px.size() / 100) << "passes 0 and 1 are (nearly) identical: " << differ << " values differ";
  // single pass: A is exactly 0 or 1, and a pixel without a particle shows the background
  size_t covered = 0;
  for (int p = 0; p < kW * kH; ++p) {
    const double A = a.px[p * 4 + 3];
    EXPECT_TRUE(A == 0.0 || A == 1.0) << "pixel " << p << " A=" << A;
    if (A == 0.0) {
      EXPECT_NEAR(a.px[p * 4 + 0], 0.1, 1e-6);
      EXPECT_NEAR(a.px[p * 4 + 1], 0.2, 1e-6);
      EXPECT_NEAR(a.px[p * 4 + 2], 0.3, 1e-6);
    }
    covered += A == 1.0;
  }
  EXPECT_GT(covered, static_cast<size_t>(kW * kH / 10));
  // two passes: A in {0, 0.5, 1}
  for (int p = 0; p < kW * kH; ++p) {
    const double A = ab.px[p * 4 + 3];
    EXPECT_TRUE(A == 0.0 || A == 0.5 || A == 1.0) << "pixel " << p << " A=" << A;
  }
}

TEST(CliOutput, PngAndTifAreTheRoundedExr) {
  nlohmann::json scene;
  const std::string dir = MakeStandardDir("formats", scene);
  WriteJson(scene, dir + "/scene.json");
  const std::string sc = dir + "/scene.json";
  for (const std::string ext : {"exr", "png", "tif"}) {
    RunResult r = RunPbvr({"render", sc, "-o", dir + "/o." + ext, "--size", "40x24"});
    ASSERT_EQ(r.exitCode, 0) << r.command << "\n" << r.err;
  }
  const Image exr = ReadImage(dir + "/o.exr");
  const Image png = ReadImage(dir + "/o.png", true), tif = ReadImage(dir + "/o.tif", true);
  ASSERT_EQ(exr.width, 40);
  ASSERT_EQ(exr.height, 24);
  ASSERT_EQ(exr.channels, 4);
  EXPECT_EQ(exr.format, "float") << "EXR must be float (half would bias the statistics)";
  ASSERT_EQ(png.width, 40);
  ASSERT_EQ(png.height, 24);
  EXPECT_EQ(png.channels, 3);
  EXPECT_EQ(png.format, "uint8");
  ASSERT_EQ(tif.width, 40);
  ASSERT_EQ(tif.height, 24);
  EXPECT_EQ(tif.channels, 3);
  EXPECT_EQ(tif.format, "uint16");
  ASSERT_GE(png.channels, 3);
  ASSERT_GE(tif.channels, 3);
  double maxPng = 0, maxTif = 0;
  for (int y = 0; y < 24; ++y)
    for (int x = 0; x < 40; ++x)
      for (int c = 0; c < 3; ++c) {
        const double v = std::clamp(exr.At(x, y, c), 0.0, 1.0);
        maxPng = std::max(maxPng, std::abs(png.At(x, y, c) - v * 255));
        maxTif = std::max(maxTif, std::abs(tif.At(x, y, c) - v * 65535));
      }
  EXPECT_LE(maxPng, 0.5 + 1e-3) << "PNG is not the rounded EXR";
  EXPECT_LE(maxTif, 0.5 + 0.05) << "TIFF is not the rounded EXR";
}

TEST(CliOutput, TimingsFileIsJson) {
  nlohmann::json scene;
  const std::string dir = MakeStandardDir("timings", scene);
  WriteJson(scene, dir + "/scene.json");
  RunResult r = RunPbvr({"render", dir + "/scene.json", "-o", dir + "/o.exr", "--timings", dir + "/t.json"});
  ASSERT_EQ(r.exitCode, 0) << r.command << "\n" << r.err;
  ASSERT_TRUE(FileExists(dir + "/t.json"));
  nlohmann::json t;
  EXPECT_NO_THROW(t = nlohmann::json::parse(ReadBytes(dir + "/t.json")));
  EXPECT_FALSE(t.is_null());
}

// The kernel binary cache (node/device/KernelBinaryCache.h): the first render builds from source and
// stores the program, the second loads it and gives the same bytes; a damaged entry (a flipped byte,
// a truncated file) is ignored, the image unchanged, and replaced; "0" turns the cache off.
TEST(CliKernelCache, StoredBinaryGivesTheSameImageAndDamageIsIgnored) {
  nlohmann::json scene;
  const std::string dir = MakeStandardDir("kcache", scene);
  WriteJson(scene, dir + "/scene.json");
  const std::string cache = dir + "/cache";
  auto render = [&](const std::string& name, const std::string& cacheDir) {
    RunResult r = RunPbvr({"render", dir + "/scene.json", "-o", dir + "/" + name + ".exr", "--passes", "3",
                           "--timings", dir + "/" + name + ".json"},
                          {{"PBVR_KERNEL_CACHE", cacheDir}});
    EXPECT_EQ(r.exitCode, 0) << r.command << "\n" << r.err;
    return nlohmann::json::parse(ReadBytes(dir + "/" + name + ".json"))["kernel_binary_cached"].get<bool>();
  };
  auto entries = [&] {
    std::vector<std::filesystem::path> files;
    for (const auto& e : std::filesystem::directory_iterator(cache)) files.push_back(e.path());
    return files;
  };
  EXPECT_FALSE(render("source", cache));
  ASSERT_EQ(entries().size(), 1u);
  EXPECT_TRUE(render("cached", cache));
  const Image reference = ReadImage(dir + "/source.exr");
  EXPECT_EQ(MaxAbsDiff(ReadImage(dir + "/cached.exr"), reference), 0.0);
  const std::filesystem::path entry = entries()[0];
  const std::string whole = ReadBytes(entry.string());
  for (const std::string& damaged : {whole.substr(0, whole.size() - 1) + char(whole.back() ^ 1),
                                     whole.substr(0, whole.size() / 2)}) {
    std::ofstream(entry, std::ios::binary | std::ios::trunc) << damaged;
    EXPECT_FALSE(render("damaged", cache));
    EXPECT_EQ(MaxAbsDiff(ReadImage(dir + "/damaged.exr"), reference), 0.0);
    EXPECT_TRUE(render("again", cache));  // replaced by the rebuilt program
  }
  EXPECT_EQ(entries().size(), 1u);
  EXPECT_FALSE(render("off", "0"));
  EXPECT_FALSE(render("off", "0"));
  EXPECT_EQ(MaxAbsDiff(ReadImage(dir + "/off.exr"), reference), 0.0);
}

// Looking down -z, parallel, the image spanning [-1, 1] in y.
CameraModel FrontParallelCamera() {
  CameraModel cam;
  cam.position = {0, 0, 5};
  cam.parallel = true;
  cam.parallelScale = 1.0;
  return cam;
}

// dir/o.exr: the box [lo, hi] (n x n x 1 cubes split as `split`, field f = 1 + grad . x) seen by
// FrontParallelCamera on a kW x kH image.
void RenderFrontBox(const std::string& dir, const Vec3& lo, const Vec3& hi, int n, CubeSplit split,
                    std::array<double, 3> grad, const TfModel& tf, const std::array<double, 3>& background,
                    int passes, int seed, Image* img) {
  auto grid = MakeBoxMesh(Box{lo, hi}, n, n, 1, split);
  AddLinearPointField(grid, "f", 1.0, grad);
  WriteMesh(grid, dir + "/box.vtu");
  const nlohmann::json scene = FieldScene("box.vtu", kW, kH, background, FrontParallelCamera(), tf, passes, seed);
  RunResult r = RenderScene(dir, scene, "o.exr");
  ASSERT_EQ(r.exitCode, 0) << r.command << "\n" << r.err;
  *img = ReadImage(dir + "/o.exr");
}

// A box that runs far past the image's right and bottom edges: most of its particles fall off the
// image, none may land anywhere else (pixel 0 included) and the pixels left of it stay empty.
TEST(CliOrientation, ParticlesOffTheImageLeaveNoTrace) {
  const std::string dir = MakeTempDir("offimage");
  const Vec3 lo{0.25, -6, -0.5}, hi{6, 0.5, 0.5};
  const CameraModel cam = FrontParallelCamera();
  const TfModel tf = TfModel::Constant({1, 1, 1}, 0.9, 0.1, {0, 2});
  Image img;
  ASSERT_NO_FATAL_FAILURE(RenderFrontBox(dir, lo, hi, 6, CubeSplit::kSixTets, {0.05, 0.05, 0}, tf, {0.2, 0.3, 0.4},
                                         64, 5, &img));
  const std::vector<int> inside = InteriorPixels(cam, kW, kH, lo, hi, 1);
  EXPECT_GT(ValueStats(img, inside, 3).mean, 0.9);  // the box is there ...
  int touched = 0;
  for (int y = 0; y < kH; ++y)
    for (int x = 0; x < kW / 2; ++x)  // ... and nothing left of x = 0 (the box starts at x = 0.25)
      touched += img.At(x, y, 3) != 0.0 || std::abs(img.At(x, y, 0) - 0.2) > 1e-6 ||
                 std::abs(img.At(x, y, 1) - 0.3) > 1e-6 || std::abs(img.At(x, y, 2) - 0.4) > 1e-6;
  EXPECT_EQ(touched, 0) << "pixel (0, 0): alpha " << img.At(0, 0, 3);
}

// Opaque box only in the upper-left quadrant: rows 0.. are the top, columns 0.. the left.
TEST(CliOrientation, RowZeroIsTopColumnZeroIsLeft) {
  const std::string dir = MakeTempDir("orient");
  const Vec3 lo{-2, 0.25, -0.5}, hi{-0.25, 2, 0.5};
  const CameraModel cam = FrontParallelCamera();
  const TfModel tf = TfModel::Constant({1, 1, 1}, 0.99, 0.02, {0, 2});
  Image img;
  ASSERT_NO_FATAL_FAILURE(RenderFrontBox(dir, lo, hi, 2, CubeSplit::kHex, {0, 0, 0}, tf, {0, 0, 0}, 2, 3, &img));
  ASSERT_EQ(img.width, kW);
  ASSERT_EQ(img.height, kH);
  // model check: the box covers the upper-left quadrant of the view
  const std::vector<int> inside = InteriorPixels(cam, kW, kH, lo, hi, 2);
  ASSERT_GT(inside.size(), 150u);
  for (int p : inside) ASSERT_TRUE(p % kW < kW / 2 && p / kW < kH / 2);
  double aIn = ValueStats(img, inside, 3).mean;
  EXPECT_GT(aIn, 0.99) << "the upper-left box is not in the upper-left of the image";
  double lower = 0, right = 0;
  int nl = 0, nr = 0;
  for (int y = 0; y < kH; ++y)
    for (int x = 0; x < kW; ++x) {
      if (y >= kH / 2 + 2) lower += img.At(x, y, 3), ++nl;
      if (x >= kW / 2 + 2) right += img.At(x, y, 3), ++nr;
    }
  EXPECT_EQ(lower / nl, 0.0) << "particles in the lower half: image upside down?";
  EXPECT_EQ(right / nr, 0.0) << "particles in the right half: image mirrored?";
}

// ---------------------------------------------------------------------------------------------
// Errors: exit code, exactly one line on stderr, naming the culprit (ExpectError).
class CliErrors : public ::testing::Test {
 protected:
  void SetUp() override { dir_ = MakeStandardDir("err", scene_); }
  RunResult Render(const nlohmann::json& scene, const std::vector<std::string>& extra = {}) {
    return RenderScene(dir_, scene, "o.exr", extra);
  }
  std::string dir_;
  nlohmann::json scene_;
};

TEST_F(CliErrors, ValidSceneRenders) {  // control: the scene the error tests mutate is fine
  RunResult r = Render(scene_);
  EXPECT_EQ(r.exitCode, 0) << r.command << "\n" << r.err;
}

TEST_F(CliErrors, MissingMeshFile) {
  scene_["mesh"] = "no_such_mesh.vtu";
  ExpectError(Render(scene_), 3, {"no_such_mesh.vtu"});
}

TEST_F(CliErrors, TruncatedMeshFile) {
  const std::string bytes = ReadBytes(dir_ + "/mesh.vtu");
  WriteText(dir_ + "/cut.vtu", bytes.substr(0, bytes.size() * 6 / 10));
  scene_["mesh"] = "cut.vtu";
  ExpectError(Render(scene_), 3, {"cut.vtu"});
}

TEST_F(CliErrors, MeshFileCutInsideAppendedData) {
  const std::string bytes = ReadBytes(dir_ + "/mesh.vtu");
  WriteText(dir_ + "/cut2.vtu", bytes.substr(0, bytes.size() - 100));  // XML header intact, data short
  scene_["mesh"] = "cut2.vtu";
  ExpectError(Render(scene_), 3, {"cut2.vtu"});
}

TEST_F(CliErrors, MeshFileWithHoleInAppendedData) {  // ends with </VTKFile>, but the data are short
  const std::string bytes = ReadBytes(dir_ + "/mesh.vtu");
  const size_t app = bytes.find("<AppendedData");
  ASSERT_NE(app, std::string::npos) << "WriteMesh no longer writes appended data";
  const size_t begin = bytes.find('_', app) + 1, end = bytes.rfind("</AppendedData>");
  ASSERT_GT(end, begin + 400);
  const size_t mid = (begin + end) / 2;
  WriteText(dir_ + "/hole.vtu", bytes.substr(0, mid) + bytes.substr(mid + 200));
  scene_["mesh"] = "hole.vtu";
  ExpectError(Render(scene_), 3, {"hole.vtu"});
}

TEST_F(CliErrors, GarbageMeshFile) {
  std::string junk = "this is not a mesh\n";
  for (int k = 0; k < 4000; ++k) junk.push_back(static_cast<char>((k * 7919 + 13) & 0xff));
  WriteText(dir_ + "/junk.vtu", junk);
  scene_["mesh"] = "junk.vtu";
  ExpectError(Render(scene_), 3, {"junk.vtu"});
}

TEST_F(CliErrors, MeshPathIsADirectory) {
  std::filesystem::create_directory(dir_ + "/adir.vtu");
  scene_["mesh"] = "adir.vtu";
  ExpectError(Render(scene_), 3, {"adir.vtu"});
}

TEST_F(CliErrors, MissingArray) {
  scene_["field"] = "no_such_array";
  ExpectError(Render(scene_), 3, {"no_such_array"});
}

TEST_F(CliErrors, NaNInField) {
  auto grid = MakeBoxMesh(Box{{-0.8, -0.8, -0.5}, {0.8, 0.8, 0.5}}, 3, 3, 2, CubeSplit::kSixTets);
  AddLinearPointField(grid, "temperature", 0.0, {0.5, 0.3, 1.0});
  grid->GetPointData()->GetArray("temperature")->SetTuple1(7, std::numeric_limits<double>::quiet_NaN());
  WriteMesh(grid, dir_ + "/nan.vtu");
  scene_["mesh"] = "nan.vtu";
  scene_["field"] = "temperature";
  ExpectError(Render(scene_), 3, {"temperature"});
}

// A hand-written ASCII .vtu: the unit cube as 5 tets; `bad` replaces one id of cell `badCell`.
std::string FiveTetVtu(int badCell, const std::string& bad) {
  const int tets[5][4] = {{0, 1, 3, 4}, {1, 2, 3, 6}, {1, 4, 5, 6}, {1, 3, 4, 6}, {3, 4, 6, 7}};
  std::string conn;
  for (int c = 0; c < 5; ++c)
    for (int k = 0; k < 4; ++k)
      conn += (c == badCell && k == 3 ? bad : std::to_string(tets[c][k])) + " ";
  return R"(<?xml version="1.0"?>
<VTKFile type="UnstructuredGrid" version="1.0" byte_order="LittleEndian" header_type="UInt64">
  <UnstructuredGrid>
    <Piece NumberOfPoints="8" NumberOfCells="5">
      <PointData Scalars="f">
        <DataArray type="Float32" Name="f" format="ascii">0 0.1 0.2 0.3 0.4 0.5 0.6 0.7</DataArray>
      </PointData>
      <Points>
        <DataArray type="Float32" NumberOfComponents="3" format="ascii">
          0 0 0  1 0 0  1 1 0  0 1 0  0 0 1  1 0 1  1 1 1  0 1 1
        </DataArray>
      </Points>
      <Cells>
        <DataArray type="Int32" Name="connectivity" format="ascii">)" +
         conn + R"(</DataArray>
        <DataArray type="Int32" Name="offsets" format="ascii">4 8 12 16 20</DataArray>
        <DataArray type="UInt8" Name="types" format="ascii">10 10 10 10 10</DataArray>
      </Cells>
    </Piece>
  </UnstructuredGrid>
</VTKFile>
)";
}

bool MentionsCell(const std::string& err, int cell) {
  const std::regex num("(^|[^0-9])" + std::to_string(cell) + "([^0-9]|$)");
  std::string lower = err;
  for (auto& ch : lower) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
  return lower.find("cell") != std::string::npos && std::regex_search(err, num);
}

TEST_F(CliErrors, OutOfRangeConnectivity) {
  // control: the same hand-written file with valid ids renders
  WriteText(dir_ + "/good.vtu", FiveTetVtu(-1, ""));
  scene_["mesh"] = "good.vtu";
  scene_.erase("camera");
  {
    RunResult r = Render(scene_);
    ASSERT_EQ(r.exitCode, 0) << "control (valid hand-written .vtu) failed: " << r.err;
  }
  WriteText(dir_ + "/badconn.vtu", FiveTetVtu(3, "12345"));
  scene_["mesh"] = "badconn.vtu";
  RunResult r = Render(scene_);
  ExpectError(r, 3, {});
  EXPECT_TRUE(MentionsCell(r.err, 3)) << "does not name cell 3: " << r.err;

  WriteText(dir_ + "/negconn.vtu", FiveTetVtu(2, "-1"));
  scene_["mesh"] = "negconn.vtu";
  RunResult rn = Render(scene_);
  ExpectError(rn, 3, {});
  EXPECT_TRUE(MentionsCell(rn.err, 2)) << "does not name cell 2: " << rn.err;
}

TEST_F(CliErrors, BadJsonSyntax) {
  WriteText(dir_ + "/broken.json", R"({"mesh": "mesh.vtu", "field": "f", "image": {"width": 32,)");
  ExpectError(RunPbvr({"render", dir_ + "/broken.json", "-o", dir_ + "/o.exr"}), 2, {"broken.json"});
}

TEST_F(CliErrors, UnknownTopLevelKey) {
  scene_["colour_map"] = "viridis";
  ExpectError(Render(scene_), 2, {"colour_map"});
}

TEST_F(CliErrors, UnknownNestedKeys) {
  nlohmann::json s = scene_;
  s["camera"]["zoom_factor"] = 2;
  ExpectError(Render(s), 2, {"zoom_factor"});
  s = scene_;
  s["render"]["quality_knob"] = 1;
  ExpectError(Render(s), 2, {"quality_knob"});
  s = scene_;
  s["transfer_function"]["gamma_fudge"] = 1;
  ExpectError(Render(s), 2, {"gamma_fudge"});
  s = scene_;
  s["image"]["depth_bits"] = 8;
  ExpectError(Render(s), 2, {"depth_bits"});
}

TEST_F(CliErrors, NonPositivePasses) {
  nlohmann::json s = scene_;
  s["render"]["passes"] = 0;
  ExpectError(Render(s), 2, {"passes"});
  s["render"]["passes"] = -3;
  ExpectError(Render(s), 2, {"passes"});
  ExpectError(Render(scene_, {"--passes", "0"}), 2, {"passes"});
}

TEST_F(CliErrors, BadSubdivideAndPassSampling) {
  nlohmann::json s = scene_;
  for (nlohmann::json bad : {nlohmann::json(6), nlohmann::json(-1), nlohmann::json(1.5), nlohmann::json("2")}) {
    s["render"]["subdivide"] = bad;
    ExpectError(Render(s), 2, {"render.subdivide"});
  }
  s["render"]["subdivide"] = 1;
  s["render"]["count"] = "rounding";
  ExpectError(Render(s), 2, {"render.subdivide", "poisson"});
  s = scene_;
  s["render"]["pass_sampling"] = "sobol";
  ExpectError(Render(s), 2, {"render.pass_sampling"});
  ExpectError(Render(scene_, {"--pass-sampling", "sobol"}), 2, {"pass-sampling"});
}

TEST_F(CliErrors, ZeroImageSize) {
  nlohmann::json s = scene_;
  s["image"]["width"] = 0;
  ExpectError(Render(s), 2, {"width"});
  s = scene_;
  s["image"]["height"] = 0;
  ExpectError(Render(s), 2, {"height"});
  ExpectError(Render(scene_, {"--size", "0x10"}), 2, {"size"});
}

TEST_F(CliErrors, MissingSceneFile) {
  ExpectError(RunPbvr({"render", dir_ + "/nope_scene.json", "-o", dir_ + "/o.exr"}), 2, {"nope_scene.json"});
}

TEST_F(CliErrors, UnknownSubcommand) {
  ExpectError(RunPbvr({"frobnicate", dir_ + "/scene.json"}), 2, {"frobnicate"});
}

TEST_F(CliErrors, RenderWithoutScene) {
  RunResult r = RunPbvr({"render"});
  ExpectError(r, 2, {});
}

// ---------------------------------------------------------------------------------------------
bool HasToken(const std::string& text, const std::string& tok) {
  const std::regex re("(^|[^0-9A-Za-z_])" + tok + "([^0-9A-Za-z_]|$)");
  return std::regex_search(text, re);
}

TEST(CliInfo, PrintsCellCountsAndArrayNames) {
  const std::string dir = MakeTempDir("info");
  auto wedges = MakeBoxMesh(Box{}, 3, 1, 1, CubeSplit::kTwoWedges);  // 6 wedges
  AddLinearPointField(wedges, "pressure_xyz", 1.0, {1, 0, 0});
  AddLinearPointField(wedges, "temp_q", 0.0, {0, 1, 0});
  WriteMesh(wedges, dir + "/wedges.vtu");
  RunResult r = RunPbvr({"info", dir + "/wedges.vtu"});
  ASSERT_EQ(r.exitCode, 0) << r.command << "\n" << r.err;
  EXPECT_TRUE(HasToken(r.out, "6")) << "no cell count 6 in:\n" << r.out;
  EXPECT_NE(r.out.find("pressure_xyz"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("temp_q"), std::string::npos) << r.out;

  auto tets = MakeBoxMesh(Box{}, 2, 1, 1, CubeSplit::kFiveTets);  // 10 tets
  AddLinearPointField(tets, "density_k", 1.0, {1, 0, 0});
  WriteMesh(tets, dir + "/tets.vtu");
  RunResult r2 = RunPbvr({"info", dir + "/tets.vtu"});
  ASSERT_EQ(r2.exitCode, 0) << r2.command << "\n" << r2.err;
  EXPECT_TRUE(HasToken(r2.out, "10")) << "no cell count 10 in:\n" << r2.out;
  EXPECT_NE(r2.out.find("density_k"), std::string::npos) << r2.out;
  EXPECT_EQ(r2.out.find("pressure_xyz"), std::string::npos) << r2.out;

  ExpectError(RunPbvr({"info", dir + "/missing.vtu"}), 3, {"missing.vtu"});
}

TEST(CliDemo, WritesNonTrivialPng) {
  const std::string dir = MakeTempDir("demo");
  RunResult r = RunPbvr({"demo", "-o", dir + "/x.png"});
  ASSERT_EQ(r.exitCode, 0) << r.command << "\n" << r.err;
  ASSERT_TRUE(FileExists(dir + "/x.png"));
  const Image img = ReadImage(dir + "/x.png", true);
  ASSERT_GT(img.width, 8);
  ASSERT_GT(img.height, 8);
  EXPECT_EQ(img.format, "uint8");
  std::set<int> distinct;
  std::vector<double> v;
  for (size_t k = 0; k < img.px.size(); ++k) {
    distinct.insert(static_cast<int>(img.px[k]));
    v.push_back(img.px[k]);
  }
  EXPECT_GT(distinct.size(), 10u) << "demo image has almost no distinct values";
  EXPECT_GT(Summarize(v).sd, 5.0) << "demo image is (nearly) uniform";
}

}  // namespace
}  // namespace pbvr::test
