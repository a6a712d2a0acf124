// Writes the averaged image with OpenImageIO: .png 8-bit RGB (rounded), .tif 16-bit RGB,
// .exr float RGBA. Row 0 = top.
#pragma once
#include <string>

#include "compositor/Image.h"

namespace pbvr {

// Throws UsageError-like std::invalid_argument for an unsupported extension and
// std::runtime_error naming the file when it cannot be written.
void WriteImage(const AveragedImage& image, const std::string& path);

}  // namespace pbvr
