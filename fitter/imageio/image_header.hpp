// What an image file is, told from its first bytes and never from its name, and its size
// read from the header before any pixel is decoded, so that a forged or huge header is
// refused by name before it reaches a decoder (OpenCV, libpng, libtiff, DCMTK).
// The limits are in imageio.hpp; docs/detection.md, "Image files", lists the rules.
#pragma once

#include <cstdint>
#include <string>

#include "imageio/imageio.hpp"

namespace carm::fit {

enum class ImageFormat { unknown, dicom, png, tiff, pnm, jpeg };

// By content:
//   dicom: "DICM" at byte 128 (DICOM Part 10), or a data set without the preamble whose
//          first three elements (two when a sequence of undefined length or the end of
//          the file follows) parse as little-endian DICOM (implicit or explicit VR),
//          starting in group 0002 or 0008, tags ascending, even lengths inside the file;
//   png:   the 8-byte PNG signature;   tiff: "II*\0", "MM\0*" or BigTIFF ("II+\0", "MM\0+");
//   pnm:   "P1".."P6", white space, then a digit (comments aside); jpeg: FF D8 FF (recognised so that it can be
//          named, never read: see unsupported_reason);
//   unknown: anything else, an empty file, or a file that cannot be opened.
ImageFormat sniff_image_format(const std::string& path);

// True for a DICOM file whose header parses and holds no Pixel Data (7FE0,0010): a
// DICOMDIR, a structured report, a presentation state. False for an image and for a file
// DCMTK cannot parse (the reader then names what is wrong).
bool dicom_without_image(const std::string& path);

// "DICOM", "PNG", "TIFF", "PNM", "JPEG", "unknown".
const char* image_format_name(ImageFormat f);

// Why files of this format are not read, in plain words; "" for a format that is read.
std::string unsupported_reason(ImageFormat f);

// An image's size: width x height pixels, `frames` images of that size.
struct ImageSize {
  std::uint64_t width = 0, height = 0, frames = 1;
};

// The size a PNG (IHDR), TIFF (first image file directory, classic or BigTIFF) or PNM
// header declares, checked against the file and against the limits. Throws ImageError
// "PATH: FIELD: what is wrong; what to do" for a damaged or forged header (bad signature,
// IHDR length / checksum / bit depth / colour type, a TIFF offset outside the file, no
// ImageWidth / ImageLength), a zero size, or a size above kMaxImagePixels.
ImageSize read_raster_header(const std::string& path, ImageFormat f);

// Throws ImageError naming `path`, `field` (where the size came from, e.g. "PNG IHDR
// width x height" or "(0028,0010) Rows x (0028,0011) Columns"), the size and the limit
// when s.width x s.height is above kMaxImagePixels or the whole file above
// kMaxFilePixels; also when either side is 0.
void check_pixel_limits(const std::string& path, const std::string& field, const ImageSize& s);

}  // namespace carm::fit
