// Pixel superimposing (section 4.2, Algorithm 4): averages the passes' nearest-particle colours in
// exact integers, background where a pass has no particle. Covers a run of pixels (a tile or the
// whole image).
#pragma once
#include <array>
#include <cstddef>
#include <cstdint>
#include <vector>

namespace pbvr {

class PassAverager {
 public:
  PassAverager(size_t pixels, std::array<double, 3> background);

  // Adds `passes` fragment images of `pixels` pixels each, pixel-major (pass p of pixel i at
  // [i * passes + p]), of the batch of epoch `epoch`: other values are no particle (FragmentOfEpoch).
  void Add(const uint64_t* fragments, int passes, uint32_t epoch);
  // RGBA floats, 4 per pixel: RGB over the background, A = fraction of passes with a particle.
  std::vector<float> Finish() const;
  int passes() const { return passes_; }
  // Sum over pixels and RGB channels of the variance of the pixel mean, estimated from the passes
  // so far (0-1 scale): E[eq. 17 error]^2 * pixels / 255^2 for an unbiased renderer.
  double SumOfMeanVariance() const;
  // Forgets all passes (a new image), keeping the memory.
  void Reset();

  // Converged tiles (error-target mode): pixel i with stop[i] set takes no further passes; its mean
  // and variance stay over the passes it had (a pixel's own count). Stopped pixels stay stopped
  // until Reset.
  void Stop(const std::vector<uint8_t>& stop);
  // Adds each pixel's sum over RGB of Var(pixel mean) to perTile[tileOf[i]] (tileOf: one entry per pixel).
  void AddMeanVarianceByTile(const std::vector<uint32_t>& tileOf, std::vector<double>& perTile) const;

 private:
  int passes_ = 0;
  std::array<double, 3> background_;
  // Exact integer sums of the 10-bit channel codes (k / 1023 is the colour): any split of the
  // passes into batches gives the same image.
  std::vector<uint64_t> sum_;    // 3 per pixel: codes of the hits
  std::vector<uint64_t> sumSq_;  // 3 per pixel: squared codes of the hits
  std::vector<uint32_t> hits_;   // passes with a particle, per pixel
  std::vector<uint32_t> stoppedAt_;  // per pixel (empty: none stopped): its passes if stopped, else 0
  uint32_t PassesOf(size_t i) const { return stoppedAt_.empty() || stoppedAt_[i] == 0 ? uint32_t(passes_) : stoppedAt_[i]; }
  double MeanVarianceOf(size_t i) const;
};

}  // namespace pbvr
