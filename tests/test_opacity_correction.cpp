// compositor/OpacityCorrection: the averaged image's pixels from the summed optical depth and the
// covered passes' colour, against the closed form alpha C + (1 - alpha) b computed here.
#include <gtest/gtest.h>

#include <cmath>

#include "common/Image.h"
#include "compositor/OpacityCorrection.h"
#include "pbvr/Error.hpp"

namespace pbvr {
namespace {

constexpr double kFixed = 4294967296.0;  // OpticalDepthImage's 2^32 units

struct Frame {
  AveragedImage image;
  OpticalDepthImage depth;
};

Frame Empty(int w, int h) {
  Frame f;
  f.image = {w, h, std::vector<float>(size_t(w) * h * 4, 0.0f)};
  f.depth = {w, h, std::vector<uint64_t>(size_t(w) * h, 0)};
  return f;
}

// Pixel i as the passes' mean leaves it: a fraction `a` of passes showed colour c, the rest b.
void SetPasses(Frame& f, size_t i, double a, const std::array<double, 3>& c, const std::array<double, 3>& b) {
  for (int k = 0; k < 3; ++k) f.image.rgba[4 * i + k] = float(a * c[size_t(k)] + (1 - a) * b[size_t(k)]);
  f.image.rgba[4 * i + 3] = float(a);
}

TEST(OpacityCorrection, CoveredPixelTakesTheExactOpacity) {
  const std::array<double, 3> b{0.1, 0.2, 0.3}, c{0.9, 0.6, 0.3};
  Frame f = Empty(1, 1);
  SetPasses(f, 0, 0.25, c, b);  // the passes saw a quarter covered
  const double lambda = 1.5;
  f.depth.sum[0] = uint64_t(lambda * kFixed);
  CorrectOpacity(f.image, f.depth, b);
  const double alpha = 1 - std::exp(-lambda);
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(f.image.rgba[size_t(k)], alpha * c[size_t(k)] + (1 - alpha) * b[size_t(k)], 1e-6);
  EXPECT_NEAR(f.image.rgba[3], alpha, 1e-6);
}

TEST(OpacityCorrection, UncoveredPixelTakesItsNearestCoveredNeighboursColour) {
  const std::array<double, 3> b{0, 0, 0}, red{1, 0, 0}, blue{0, 0, 1};
  Frame f = Empty(40, 1);
  SetPasses(f, 10, 0.75, red, b);  // 3 pixels from pixel 13
  SetPasses(f, 16, 0.25, blue, b);  // 3 pixels from 13 on the other side
  SetPasses(f, 30, 0.5, blue, b);   // 17 from 13: beyond the rings that reach 10 and 16
  for (size_t i : {13u, 39u}) f.depth.sum[i] = uint64_t(0.5 * kFixed);
  CorrectOpacity(f.image, f.depth, b);
  const double alpha = 1 - std::exp(-0.5);
  // Pooled over the ring of radius 4 (the first of 1, 2, 4 that holds a covered pixel), weighted
  // by coverage: (0.75 red + 0.25 blue) / 1.
  EXPECT_NEAR(f.image.rgba[4 * 13 + 0], alpha * 0.75, 1e-6);
  EXPECT_NEAR(f.image.rgba[4 * 13 + 2], alpha * 0.25, 1e-6);
  EXPECT_NEAR(f.image.rgba[4 * 13 + 3], alpha, 1e-6);
  // Pixel 39: nothing covered within 8 pixels: the background, coverage 0.
  for (int k = 0; k < 4; ++k) EXPECT_EQ(f.image.rgba[4 * 39 + size_t(k)], 0.0f);
  // Pixels without optical depth keep the passes' values.
  EXPECT_NEAR(f.image.rgba[4 * 10 + 0], 0.75, 1e-6);
  EXPECT_NEAR(f.image.rgba[4 * 10 + 3], 0.75, 1e-6);
}

TEST(OpacityCorrection, SizeMismatchIsAUsageError) {
  Frame f = Empty(4, 4);
  f.depth = {4, 2, std::vector<uint64_t>(8, 0)};
  EXPECT_THROW(CorrectOpacity(f.image, f.depth, {0, 0, 0}), UsageError);
}

}  // namespace
}  // namespace pbvr
