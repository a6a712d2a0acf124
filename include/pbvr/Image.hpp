// The image a frame produces.
#pragma once
#include <string>
#include <vector>

namespace pbvr {

// The averaged image: RGB composited over the background, A = the ray-integrated opacity where the
// frame's opacity is from rays (RenderSpec::RaysOpacity(), the default where it can), else the
// fraction of passes with a particle in the pixel (coverage). Row 0 is the top. Empty on ranks
// other than 0.
struct Image {
  int width = 0, height = 0;
  std::vector<float> rgba;  // 4 floats per pixel
  bool Empty() const { return rgba.empty(); }
};

// Writes `image` by its extension: .png 8-bit RGB, .tif 16-bit RGB, .exr float RGBA (A = coverage).
// Throws UsageError for another extension or a file that cannot be written. The image goes to a
// temporary file in the same directory, renamed into place: a failed write leaves an existing
// file as it was.
void WriteImage(const Image& image, const std::string& path);

}  // namespace pbvr
