// The averaged image with each pixel's opacity taken from its optical depth instead of its
// passes' coverage (render.opacity "rays", node/opacity/ProjectedOpacity.h).
//
// A pass shows the pixel's background with probability T = exp(-Lambda) and otherwise the colour
// of its nearest particle, so E[pass] = (1 - T) C + T b, where C is the mean colour of the covered
// passes. The averaged pixel holds the fraction A of covered passes and their mean over all passes,
// m = A C^ + (1 - A) b; the corrected pixel is (1 - T) C^ + T b with C^ = (m - (1 - A) b) / A, the
// covered passes' mean colour. Its error is that of C^ alone: the coverage term alpha(1-alpha)/L of
// each pass's variance is gone. C^ is a ratio (consistent, its bias O(1/(alpha L))). A pixel that
// no pass covered (probability (1 - alpha)^L) has no colour of its own: it takes the pooled colour
// of the covered pixels within 1, 2, 4 ... kNeighbourhood pixels (the nearest ring that has one),
// which biases it far less than the background would at the few passes this mode needs; with
// none, it keeps the background.
#pragma once
#include <array>

#include "common/Image.h"
#include "common/OpticalDepthImage.h"

namespace pbvr {

constexpr int kNeighbourhood = 8;

void CorrectOpacity(AveragedImage& image, const OpticalDepthImage& depth, const std::array<double, 3>& background);

}  // namespace pbvr
