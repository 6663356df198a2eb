// Reading X-ray images: PNG/TIFF through OpenCV, DICOM (single or multi-frame, any
// transfer syntax DCMTK decodes, JPEG-lossless included) through DCMTK, with the
// acquisition tags the calibration needs. Writing 16-bit PNG and DICOM atomically.
#pragma once

#include <cstdint>
#include <opencv2/core.hpp>
#include <stdexcept>
#include <string>
#include <vector>

#include "geometry/readout.hpp"

namespace carm::fit {

// Decoding limits, checked from the header before any pixel is decoded (PNG IHDR, TIFF
// first directory, PNM header, DICOM Rows / Columns / Number of Frames); a file above
// them is refused by name with its size and the limit. 1 Mpx = 2^20 pixels.
inline constexpr std::uint64_t kMaxImagePixels = std::uint64_t(1) << 26;  // 64 Mpx, one image
inline constexpr std::uint64_t kMaxFilePixels = std::uint64_t(1) << 28;   // 256 Mpx, all frames

// What a numeric acquisition tag held. `tag` names it ("(0018,1510)
// PositionerPrimaryAngle"; "" when the file has no DICOM tags); `detail` says what is
// wrong with an invalid value ("\"abc\" is not a number", "-1000 mm is outside [300,
// 2000] mm").
enum class TagStatus { missing, empty, invalid, ok };
struct TagReading {
  TagStatus status = TagStatus::missing;
  std::string tag, detail;
};

// What a file says about its acquisition. A `has_*` flag is true only for a tag that holds
// a number inside the physical range (alpha [-185, 185] deg, beta [-95, 95] deg, SID
// [300, 2000] mm, pitch [0.05, 2.0] mm); the value is 0 otherwise, and the matching
// `*_tag` says whether the tag was missing, empty or invalid.
struct ImageMeta {
  int width = 0, height = 0, frames = 1;
  int bits_stored = 0;
  bool has_alpha = false, has_beta = false, has_sid = false, has_spacing = false;
  double alpha_deg = 0;             // (0018,1510) Positioner Primary Angle
  double beta_deg = 0;              // (0018,1511) Positioner Secondary Angle
  double sid_mm = 0;                // (0018,1110) Distance Source To Detector
  double pixel_spacing_mm = 0;      // (0018,1164) Imager Pixel Spacing, row spacing; else
                                    // (0028,0030) Pixel Spacing when not calibrated
  TagReading alpha_tag, beta_tag, sid_tag, spacing_tag;
  std::string manufacturer, model;  // (0008,0070), (0008,1090)
  std::string photometric;          // (0028,0004), "" for non-DICOM files
  // (0018,7034) Field of View Horizontal Flip and (0018,7032) Field of View Rotation, as
  // found (trimmed; "" when missing or empty): the read-out they declare is run_readout's.
  std::string fov_flip, fov_rotation;
  bool is_dicom = false;
  std::string format;               // "DICOM", "PNG", "TIFF", "PNM"; "" when not read
};

// Bad or unreadable input; the message names the file and, for a missing tag, the tag.
struct ImageError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// True when `path` is DICOM by content: "DICM" at byte 128, or a data set without the
// preamble that parses as DICOM (image_header.hpp says how). The name plays no part.
bool is_dicom_file(const std::string& path);

// A folder's files sorted by name: the images (DICOM with Pixel Data, PNG, TIFF, PNM,
// told by content, whatever the extension: Siemens `.IMA`, PACS files without one) and
// every other entry with the reason it is skipped (JPEG, not an image, a DICOM file
// without an image such as DICOMDIR, a sub-folder, unreadable). Not recursive.
// Throws ImageError naming `dir` when it cannot be listed.
struct SkippedFile {
  std::string path, reason;
};
struct ImageFolderListing {
  std::vector<std::string> images;
  std::vector<SkippedFile> skipped;
};
ImageFolderListing list_image_folder(const std::string& dir);

// One line for the skipped entries, "" when there are none:
//   "DIR: skipped 3 files: a.json, b.txt (not an image: no DICOM, PNG, TIFF or PNM
//    signature); c.jpg (JPEG, not read: ...)"
// (file names, grouped by reason, at most 20 names, then "and N more").
std::string skipped_files_line(const std::string& dir, const ImageFolderListing& listing);

// Header only (no pixel decoding), with the size checked against the limits. Throws
// ImageError.
ImageMeta read_dicom_meta(const std::string& path);

// All frames of a DICOM file, each a single-channel cv::Mat of CV_16U (unsigned stored
// values), CV_16S (signed) or CV_8U, rows x columns, stored values (no VOI window, no
// modality rescale). `meta` may be NULL. Throws ImageError.
std::vector<cv::Mat> read_dicom_frames(const std::string& path, ImageMeta* meta);

// Any supported file as a list of frames: DICOM as above; PNG, TIFF, PNM as one grey
// frame (colour is converted to grey; 8 or 16 bit kept). The format is told by content;
// JPEG and anything else are refused with the reason. The size is checked against the
// limits from the header before decoding. Throws ImageError "PATH: FIELD: what is wrong".
std::vector<cv::Mat> read_image_frames(const std::string& path, ImageMeta* meta);

// Geometry values a user may supply for a file that lacks them; NaN = not supplied.
struct GeometryOverride {
  double alpha_deg, beta_deg, sid_mm;
  GeometryOverride();
};

// Fills alpha/beta/SID from `ov` where supplied (a supplied value replaces the tag's).
// Throws one ImageError naming `path` and every tag that is still unusable at once, each
// worded by its state, then how to supply the values:
//   "PATH: (0018,1510) PositionerPrimaryAngle: present but empty; (0018,1110)
//    DistanceSourceToDetector: missing; supply ..."
// A pixel spacing tag that is present but invalid is named in the same message (an empty
// or missing one is not an error: the dataset then has no pixel pitch; detect_dataset
// warns about an empty one). A file without tags (PNG, TIFF, PNM) is never asked for a
// DICOM tag: "PATH: a PNG file carries no acquisition geometry (it has no DICOM tags):
// alpha, beta, SID unknown; supply ...".
void require_geometry(ImageMeta* meta, const std::string& path, const GeometryOverride& ov);

// require_geometry for a whole run, from the headers only (no pixel decoding), before any
// detection: every unusable tag named once, by its state, with how many files have it and
// the first three of them, so a folder of 40 console exports with empty angle tags gives
// one line, not 40 and not the first file only:
//   "40 of 40 images lack a usable acquisition geometry: (0018,1510)
//    PositionerPrimaryAngle: present but empty in 40 files (a/1.IMA, a/2.IMA, a/3.IMA and
//    37 more); ...; supply the values (...)"
// With exactly one such file the message is require_geometry's for it. `ov[i]` (NaN =
// from the file) belongs to paths[i]; `ov` may be shorter. A file that is not read (JPEG,
// not an image) is passed over: the reader refuses it with the reason. Throws ImageError
// (also for a DICOM file whose header cannot be read).
void require_geometry_all(const std::vector<std::string>& paths,
                          const std::vector<GeometryOverride>& ov);

// The detector read-out of a run (the dataset's image.readout, docs/dataset-format.md),
// from the headers only. `option` (carm-detect / carm-fit --readout; null = not given)
// beats the tags; a file whose tags say otherwise gets one note into *notes (may be null)
// naming the tag and the first such file. Without it, each DICOM file's tags decide:
// (0018,7034) FieldOfViewHorizontalFlip YES = mirrored-u, NO or absent = proper;
// (0018,7032) FieldOfViewRotation 0 or absent as it is, 180 the same (a half turn, which
// the fit's rotation absorbs), 90 or 270 (any other value) refused naming the tag, as is a
// flip value other than YES / NO. Files without DICOM tags (PNG, TIFF, PNM) declare
// nothing: proper unless the option says otherwise. Files that disagree are refused naming
// the first of each read-out. Throws ImageError.
Readout run_readout(const std::vector<std::string>& paths, const Readout* option,
                    std::vector<std::string>* notes);

// The one warning of a run for pitch tags that are present but empty (not an error: the
// dataset then has no pixel pitch):
//   "(0018,1164) ImagerPixelSpacing: present but empty in 2 files (a.IMA, b.IMA) of 12
//    images; no pixel pitch taken from them"
std::string empty_spacing_warning(const std::vector<std::string>& paths, const std::string& tag,
                                  std::size_t n_images);

// Writes a CV_8U or CV_16U single-channel image as PNG through a temporary file and a
// rename. Throws ImageError.
void write_png_atomic(const std::string& path, const cv::Mat& image);

// Writes `frames` as one X-Ray Angiographic Image Storage file (SOP class
// 1.2.840.10008.5.1.4.1.1.12.1, Modality XA), explicit VR little endian, new study, series
// and instance UIDs from DCMTK, through a temporary file and a rename (util/output_set.hpp).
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
// save_dicom writes `path` directly (for OutputSet::write_with, which gives it a temp).
void save_dicom(const std::string& path, const std::vector<cv::Mat>& frames,
                const ImageMeta& meta);
void write_dicom_atomic(const std::string& path, const std::vector<cv::Mat>& frames,
                        const ImageMeta& meta);

}  // namespace carm::fit
