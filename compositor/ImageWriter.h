// Writes the averaged image with OpenImageIO: .png 8-bit RGB (rounded), .tif 16-bit RGB,
// .exr float RGBA. Row 0 = top.
#pragma once
#include <string>

#include "common/Image.h"

namespace pbvr {

// Throws UsageError naming the file for an unsupported extension or when it cannot be written.
// Writes a temporary file next to `path` and renames it into place (common/SafeOutput.h), so a
// failed write leaves an existing file as it was.
void WriteImage(const AveragedImage& image, const std::string& path);
// The checks WriteImage can make before rendering: a supported extension, an existing directory,
// not a directory itself.
void CheckImagePath(const std::string& path);

// The bytes of `image` as a file of `format` ("png", "exr" as WriteImage writes them; "jpg":
// 8-bit RGB, quality 90), made in memory: nothing touches the file system.
std::string EncodeImage(const AveragedImage& image, const std::string& format);

}  // namespace pbvr
