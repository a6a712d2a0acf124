// Image error of the paper's eq. 17 on the 0-255 scale, E = sqrt(sum(dR^2 + dG^2 + dB^2) / M), with
// PSNR and max channel error; any OpenImageIO format (RGB of each; alpha ignored).
#pragma once
#include <string>

namespace pbvr {

struct ImageError {
  double e17 = 0;       // eq. 17, 0-255 scale
  double psnr = 0;      // dB, 255 peak, per-channel mean squared error
  double maxError = 0;  // largest channel difference, 0-255 scale
  long pixels = 0;
};

// Throws DataError (unreadable file, a NaN or infinite RGB value), std::invalid_argument (size
// mismatch) or UsageError (the difference image cannot be written).
// `diffPath` (optional): writes |A - B| x `diffScale` as an image, through a temporary file renamed
// into place.
ImageError CompareImages(const std::string& a, const std::string& b, const std::string& diffPath = "",
                         double diffScale = 10.0);

}  // namespace pbvr
