// Pixel superimposing (section 4.2, Algorithm 4): averages the passes' nearest-particle colours in
// exact integers, background where a pass has no particle. Covers a run of pixels (a tile or the
// whole image). Work per batch is over the pixels the batch covered, not the run: a pixel no pass
// reached is the background, made once from the pass count.
#pragma once
#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <utility>
#include <vector>

#include "compositor/VarianceTerms.h"

namespace pbvr {

class PassAverager {
 public:
  PassAverager(size_t pixels, std::array<double, 3> background);

  // Adds `passes` fragment images of `pixels` pixels each, pixel-major (pass p of pixel i at
  // [i * passes + p]), of the batch of epoch `epoch`: other values are no particle (FragmentOfEpoch).
  // Only pixels [first, end) are read: the caller vouches that the others hold no particle of the
  // batch (FragmentBatch's range).
  void Add(const uint64_t* fragments, int passes, uint32_t epoch, size_t first = 0, size_t end = SIZE_MAX);
  // The smallest run [first, end) holding every pixel that any Add since Reset read ({0, 0}: none).
  // Outside it every pixel is NoParticle(its passes).
  std::pair<size_t, size_t> Covered() const {
    return coveredFirst_ < coveredEnd_ ? std::pair<size_t, size_t>{coveredFirst_, coveredEnd_} : std::pair<size_t, size_t>{0, 0};
  }
  // RGBA of a pixel without a particle in any of its n passes, as Finish computes it (bit for bit).
  static std::array<float, 4> NoParticle(uint32_t n, const std::array<double, 3>& background);
  // Whether any pixel was stopped (Stop) since Reset: pixels then differ in their pass counts.
  bool AnyStopped() const { return !stoppedAt_.empty(); }
  // Finish's RGBA of pixels [first, end) only, into rgba (4 per pixel, rgba[0] = pixel first).
  void FinishInto(size_t first, size_t end, float* rgba) const;
  // RGBA floats, 4 per pixel: RGB over the background, A = fraction of passes with a particle.
  std::vector<float> Finish() const;
  int passes() const { return passes_; }
  // Sum over pixels and RGB channels of the variance of the pixel mean, estimated from the passes
  // so far (0-1 scale): E[eq. 17 error]^2 * pixels / 255^2 for an unbiased renderer.
  double SumOfMeanVariance() const { return LocalVarianceTerms().Total(); }
  // Forgets all passes (a new image), keeping the memory; clears only the run covered since the last Reset.
  void Reset();

  // Converged tiles (error-target mode): pixel i with stop[i] set takes no further passes; its mean
  // and variance stay over the passes it had (a pixel's own count). Stopped pixels stay stopped
  // until Reset.
  void Stop(const std::vector<uint8_t>& stop);
  // Adds each pixel's sum over RGB of Var(pixel mean) to perTile[tileOf[i]] (tileOf: one entry per pixel).
  void AddMeanVarianceByTile(const std::vector<uint32_t>& tileOf, std::vector<double>& perTile) const;

  // render.opacity "rays": `depth` holds this run's pixels' optical depth (OpticalDepthImage's fixed
  // point, one per pixel, kept alive by the caller until Reset), nullptr for the passes' own
  // opacity. A pixel with Lambda > 0 is then shown as alpha C^ + (1 - alpha) b
  // (compositor/OpacityCorrection.h), C^ the mean of its h covered passes, so the variances above
  // become alpha^2 s^2 / h per channel, s^2 the covered passes' sample variance; with h < 2, the
  // pool of VarianceTerms over max(h, 1) (a pixel no pass covered takes its neighbours' colour:
  // counted as one covered pass). Finish is unchanged.
  void UseOpticalDepth(const uint64_t* depth) { depth_ = depth; }
  // SumOfMeanVariance's parts over this run (VarianceTerms.h).
  VarianceTerms LocalVarianceTerms() const;
  // The pool (VarianceTerms::Pool of all ranks' terms) that AddMeanVarianceByTile gives pixels with
  // h < 2, until Reset; without it, this run's own.
  void SetPool(double pool) { pool_ = pool; }

 private:
  int passes_ = 0;
  std::array<double, 3> background_;
  // Exact integer sums of the 10-bit channel codes (k / 1023 is the colour): any split of the
  // passes into batches gives the same image.
  std::vector<uint64_t> sum_;    // 3 per pixel: codes of the hits
  std::vector<uint64_t> sumSq_;  // 3 per pixel: squared codes of the hits
  std::vector<uint32_t> hits_;   // passes with a particle, per pixel
  std::vector<uint32_t> stoppedAt_;
  // Covered(): the sums are zero outside [coveredFirst_, coveredEnd_) (empty while first >= end).
  size_t coveredFirst_ = SIZE_MAX, coveredEnd_ = 0;  // per pixel (empty: none stopped): its passes if stopped, else 0
  const uint64_t* depth_ = nullptr;  // UseOpticalDepth
  double pool_ = NAN;                // SetPool's; NaN: none
  uint32_t PassesOf(size_t i) const { return stoppedAt_.empty() || stoppedAt_[i] == 0 ? uint32_t(passes_) : stoppedAt_[i]; }
  // Pixel i's terms added into `terms`.
  void AddPixelTerms(size_t i, VarianceTerms& terms) const;
};

}  // namespace pbvr
