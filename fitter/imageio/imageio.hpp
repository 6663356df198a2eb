// Reading X-ray images: PNG/TIFF through OpenCV, DICOM (single or multi-frame, any
// transfer syntax DCMTK decodes, JPEG-lossless included) through DCMTK, with the
// acquisition tags the calibration needs. Writing 16-bit PNG and DICOM atomically.
#pragma once

#include <opencv2/core.hpp>
#include <stdexcept>
#include <string>
#include <vector>

namespace carm::fit {

// What a file says about its acquisition. A `has_*` flag is false when the tag is absent
// or empty; the value is then 0.
struct ImageMeta {
  int width = 0, height = 0, frames = 1;
  int bits_stored = 0;
  bool has_alpha = false, has_beta = false, has_sid = false, has_spacing = false;
  double alpha_deg = 0;             // (0018,1510) Positioner Primary Angle
  double beta_deg = 0;              // (0018,1511) Positioner Secondary Angle
  double sid_mm = 0;                // (0018,1110) Distance Source To Detector
  double pixel_spacing_mm = 0;      // (0018,1164) Imager Pixel Spacing, row spacing
  std::string manufacturer, model;  // (0008,0070), (0008,1090)
  std::string photometric;          // (0028,0004), "" for non-DICOM files
  bool is_dicom = false;
};

// Bad or unreadable input; the message names the file and, for a missing tag, the tag.
struct ImageError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// True when `path` carries the DICOM preamble magic "DICM" at byte 128.
bool is_dicom_file(const std::string& path);

// By name only: .png, .tif, .tiff, .dcm, .pgm (any case), or no extension (consoles export
// DICOM files without one). The one rule every folder scan of images uses.
bool has_image_file_name(const std::string& path);

// Header only (no pixel decoding). Throws ImageError.
ImageMeta read_dicom_meta(const std::string& path);

// All frames of a DICOM file, each a single-channel cv::Mat of CV_16U (unsigned stored
// values), CV_16S (signed) or CV_8U, rows x columns, stored values (no VOI window, no
// modality rescale). `meta` may be NULL. Throws ImageError.
std::vector<cv::Mat> read_dicom_frames(const std::string& path, ImageMeta* meta);

// Any supported file as a list of frames: DICOM as above; PNG/TIFF/others that OpenCV
// reads as one grey frame (colour is converted to grey; 8 or 16 bit kept). Throws.
std::vector<cv::Mat> read_image_frames(const std::string& path, ImageMeta* meta);

// Geometry values a user may supply for a file that lacks them; NaN = not supplied.
struct GeometryOverride {
  double alpha_deg, beta_deg, sid_mm;
  GeometryOverride();
};

// Fills missing alpha/beta/SID from `ov`, or throws ImageError naming `path` and the
// missing tag and saying how to supply it.
void require_geometry(ImageMeta* meta, const std::string& path, const GeometryOverride& ov);

// Writes a CV_8U or CV_16U single-channel image as PNG through a temporary file and a
// rename. Throws ImageError.
void write_png_atomic(const std::string& path, const cv::Mat& image);

// Writes `frames` as one X-Ray Angiographic Image Storage file (SOP class
// 1.2.840.10008.5.1.4.1.1.12.1, Modality XA), explicit VR little endian, new study, series
// and instance UIDs from DCMTK, through a temporary file `path + ".tmp"` and a rename.
//   frames: one or more CV_16U single-channel images of one size; more than one gives a
//           multi-frame file (Number of Frames, Frame Increment Pointer -> Frame Time).
//           Values are intensities (brighter = more transmitted) below 2^bits_stored.
//   meta:   bits_stored (1..16; 0 = 16); alpha/beta/SID/spacing written to (0018,1510),
//           (0018,1511), (0018,1110), (0018,1164) only where its has_* flag is set (so a
//           test can leave a tag out); manufacturer (0008,0070) and model (0008,1090)
//           where not empty; photometric "" or "MONOCHROME2" stores the values as given,
//           "MONOCHROME1" stores 2^bits_stored - 1 - value, as a console that inverts
//           does (the file then displays like the MONOCHROME2 one). width, height,
//           frames and is_dicom are taken from `frames`, not from `meta`.
// Throws ImageError naming `path` (bad frames, a value too large for bits_stored, an
// unknown photometric, a failed write); nothing is left at `path` or its temporary then.
void write_dicom_atomic(const std::string& path, const std::vector<cv::Mat>& frames,
                        const ImageMeta& meta);

}  // namespace carm::fit
