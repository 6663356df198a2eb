#include "imageio/imageio.hpp"

#include "dataset/physical_ranges.hpp"
#include "imageio/image_header.hpp"
#include "util/decimals.hpp"  // significant
#include "util/file_io.hpp"
#include "util/output_set.hpp"

#include <dcmtk/config/osconfig.h>
#include <dcmtk/dcmdata/dcdeftag.h>
#include <dcmtk/dcmdata/dcfilefo.h>
#include <dcmtk/dcmdata/dcrledrg.h>
#include <dcmtk/dcmdata/dcuid.h>
#include <dcmtk/dcmjpeg/djdecode.h>
#include <dcmtk/dcmjpls/djdecode.h>
#include <dcmtk/oflog/oflog.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <limits>
#include <mutex>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>

namespace carm::fit {

namespace {

// Before any DCMTK call: the decoders, and DCMTK's own log lines ("W: DcmItem: Length of
// element ... is odd", "E: DcmElement: ...") off, so that a damaged file gives the tools'
// one-line message only (the OFCondition text it quotes says what DCMTK found).
void register_codecs_once() {
  static std::once_flag once;
  std::call_once(once, [] {
    OFLog::configure(OFLogger::OFF_LOG_LEVEL);
    DJDecoderRegistration::registerCodecs();
    DJLSDecoderRegistration::registerCodecs();
    DcmRLEDecoderRegistration::registerCodecs();
  });
}

// A tag's name as the messages give it: "(0018,1510) PositionerPrimaryAngle".
std::string tag_label(const DcmTagKey& key) {
  DcmTag tag(key);
  std::string group_element = key.toString().c_str();  // "(7fe0,0010)": DICOM writes hex upper case
  std::transform(group_element.begin(), group_element.end(), group_element.begin(),
                 [](unsigned char c) { return char(std::toupper(c)); });
  return group_element + " " + tag.getTagName();
}

// "(0028,0010) Rows x (0028,0011) Columns" [" x (0028,0008) NumberOfFrames"]
std::string size_fields(const ImageMeta& m) {
  return tag_label(DCM_Rows) + " x " + tag_label(DCM_Columns) +
         (m.frames > 1 ? " x " + tag_label(DCM_NumberOfFrames) : "");
}

// A DICOM value without its padding (spaces, and NULs).
std::string trimmed(std::string t) {
  const auto space = [](unsigned char c) { return std::isspace(c) || c == 0; };
  while (!t.empty() && space(t.back())) t.pop_back();
  while (!t.empty() && space(t.front())) t.erase(t.begin());
  return t;
}

// A numeric acquisition tag, told apart: missing, present with no value, a value that is
// not one number, a number outside [lo, hi] `unit`, or usable (*out set). Decimal String
// values are parsed here, strictly (DCMTK's own conversion reads "abc" as 0).
TagReading read_number_tag(DcmItem* ds, const DcmTagKey& key, double lo, double hi,
                           const char* unit, double* out) {
  TagReading r;
  r.tag = tag_label(key);
  DcmElement* el = nullptr;
  if (!ds->findAndGetElement(key, el).good() || !el) return r;  // missing
  r.status = TagStatus::empty;
  OFString value;
  if (el->getLength() == 0 || el->getVM() == 0) return r;
  if (!el->getOFString(value, 0, OFTrue).good()) {
    r.status = TagStatus::invalid;
    r.detail = "the value cannot be read";
    return r;
  }
  const std::string text = trimmed(value.c_str());
  if (text.empty()) return r;  // only padding: empty
  r.status = TagStatus::invalid;
  char* end = nullptr;
  const double v = std::strtod(text.c_str(), &end);
  if (end == text.c_str() || *end != '\0' || !std::isfinite(v)) {
    r.detail = "\"" + text + "\" is not a number";
    return r;
  }
  if (v < lo || v > hi) {
    r.detail = significant(v, 6) + " " + unit + " is outside [" + significant(lo, 6) + ", " +
               significant(hi, 6) + "] " + unit;
    return r;
  }
  r.status = TagStatus::ok;
  *out = v;
  return r;
}

std::string get_string(DcmItem* ds, const DcmTagKey& key) {
  OFString s;
  if (!ds->findAndGetOFString(key, s).good()) return "";
  return std::string(s.c_str());
}

void load(DcmFileFormat* ff, const std::string& path) {
  register_codecs_once();
  OFCondition st = ff->loadFile(path.c_str());
  if (!st.good()) throw ImageError(path + ": not a readable DICOM file (" + st.text() + ")");
}

ImageMeta meta_of(DcmDataset* ds, const std::string& path) {
  ImageMeta m;
  m.is_dicom = true;
  m.format = "DICOM";
  Uint16 rows = 0, cols = 0, bits = 0;
  const bool has_rows = ds->findAndGetUint16(DCM_Rows, rows).good();
  const bool has_cols = ds->findAndGetUint16(DCM_Columns, cols).good();
  if (!has_rows || !has_cols)
    throw ImageError(path + ": " +
                     (has_rows ? "" : tag_label(DCM_Rows) + ": missing" + (has_cols ? "" : "; ")) +
                     (has_cols ? "" : tag_label(DCM_Columns) + ": missing") +
                     "; the DICOM file holds no image");
  m.width = cols;
  m.height = rows;
  ds->findAndGetUint16(DCM_BitsStored, bits);
  m.bits_stored = bits;
  if (ds->tagExists(DCM_NumberOfFrames)) {
    // Integer String: one positive integer; anything else would silently become 1 frame.
    OFString text;
    ds->findAndGetOFString(DCM_NumberOfFrames, text);
    const std::string t = trimmed(text.c_str());  // c_str(): no NUL inside
    char* end = nullptr;
    const long n = t.empty() ? 0 : std::strtol(t.c_str(), &end, 10);
    if (t.empty())
      throw ImageError(path + ": " + tag_label(DCM_NumberOfFrames) + ": present but empty; " +
                       "the file is damaged (export it again)");
    if (*end != '\0' || n < 1 || n > 0x7FFFFFFF)
      throw ImageError(path + ": " + tag_label(DCM_NumberOfFrames) + ": present but invalid: \"" +
                       t + "\" is not a positive whole number; the file is damaged (export it "
                       "again)");
    m.frames = int(n);
  }
  check_pixel_limits(path, size_fields(m),
                     {std::uint64_t(cols), std::uint64_t(rows), std::uint64_t(m.frames)});
  // The physical ranges every carm tool uses (docs/dataset-format.md).
  m.alpha_tag = read_number_tag(ds, DCM_PositionerPrimaryAngle, -kAlphaMaxAbsDeg,
                                kAlphaMaxAbsDeg, "deg", &m.alpha_deg);
  m.beta_tag = read_number_tag(ds, DCM_PositionerSecondaryAngle, -kBetaMaxAbsDeg,
                               kBetaMaxAbsDeg, "deg", &m.beta_deg);
  m.sid_tag = read_number_tag(ds, DCM_DistanceSourceToDetector, kSidMinMm, kSidMaxMm, "mm",
                              &m.sid_mm);
  m.spacing_tag = read_number_tag(ds, DCM_ImagerPixelSpacing, kPixelPitchMinMm,
                                  kPixelPitchMaxMm, "mm", &m.pixel_spacing_mm);
  // Pixel Spacing (0028,0030) is the detector pitch only when no calibration to an object
  // is declared (Pixel Spacing Calibration Type (0028,0A02) absent); some consoles write
  // only it.
  if (m.spacing_tag.status == TagStatus::missing && !ds->tagExists(DCM_PixelSpacingCalibrationType))
    m.spacing_tag = read_number_tag(ds, DCM_PixelSpacing, kPixelPitchMinMm, kPixelPitchMaxMm,
                                    "mm", &m.pixel_spacing_mm);
  m.has_alpha = m.alpha_tag.status == TagStatus::ok;
  m.has_beta = m.beta_tag.status == TagStatus::ok;
  m.has_sid = m.sid_tag.status == TagStatus::ok;
  m.has_spacing = m.spacing_tag.status == TagStatus::ok;
  m.manufacturer = get_string(ds, DCM_Manufacturer);
  m.model = get_string(ds, DCM_ManufacturerModelName);
  m.photometric = get_string(ds, DCM_PhotometricInterpretation);
  m.fov_flip = trimmed(get_string(ds, DCM_FieldOfViewHorizontalFlip));
  m.fov_rotation = trimmed(get_string(ds, DCM_FieldOfViewRotation));
  return m;
}

// A Decimal String (DS) value: at most 16 characters, so the shortest %g that fits.
std::string decimal_string(double v) {
  char buf[32];
  for (int prec = 15; prec > 0; --prec) {
    std::snprintf(buf, sizeof buf, "%.*g", prec, v);
    if (std::strlen(buf) <= 16) break;
  }
  return buf;
}

void put(DcmDataset* ds, const DcmTagKey& key, const std::string& value, const std::string& path) {
  const OFCondition st = ds->putAndInsertString(key, value.c_str());
  if (!st.good())
    throw ImageError(path + ": cannot set DICOM tag " + DcmTag(key).getTagName() + " to \"" +
                     value + "\": " + st.text());
}

}  // namespace

bool is_dicom_file(const std::string& path) {
  return sniff_image_format(path) == ImageFormat::dicom;
}

bool dicom_without_image(const std::string& path) {
  DcmFileFormat ff;
  register_codecs_once();
  if (!ff.loadFile(path.c_str(), EXS_Unknown, EGL_noChange, 4096).good()) return false;
  return !ff.getDataset()->tagExists(DCM_PixelData);
}

ImageMeta read_dicom_meta(const std::string& path) {
  DcmFileFormat ff;
  load(&ff, path);  // large elements (Pixel Data) are left on disk
  return meta_of(ff.getDataset(), path);
}

std::vector<cv::Mat> read_dicom_frames(const std::string& path, ImageMeta* meta) {
  DcmFileFormat ff;
  load(&ff, path);
  DcmDataset* ds = ff.getDataset();
  ImageMeta m = meta_of(ds, path);
  Uint16 spp = 1, alloc = 0, repr = 0;
  ds->findAndGetUint16(DCM_SamplesPerPixel, spp);
  ds->findAndGetUint16(DCM_BitsAllocated, alloc);
  ds->findAndGetUint16(DCM_PixelRepresentation, repr);
  if (spp != 1)
    throw ImageError(path + ": " + tag_label(DCM_SamplesPerPixel) + ": " + std::to_string(spp) +
                     "; only grey images (1 sample per pixel) are read");
  if (alloc != 8 && alloc != 16)
    throw ImageError(path + ": " + tag_label(DCM_BitsAllocated) + ": " + std::to_string(alloc) +
                     "; only 8 and 16 bits allocated are read");
  if (!ds->tagExists(DCM_BitsStored)) m.bits_stored = alloc;
  if (m.bits_stored < 1 || m.bits_stored > alloc)
    throw ImageError(path + ": " + tag_label(DCM_BitsStored) + ": " + std::to_string(m.bits_stored) +
                     " is outside 1.." + std::to_string(alloc) + " (" + tag_label(DCM_BitsAllocated) +
                     "); the file is damaged (export it again)");
  if (!ds->tagExists(DCM_PixelData))
    throw ImageError(path + ": " + tag_label(DCM_PixelData) +
                     ": missing; the DICOM file holds no image");
  // Decompress in place to native little-endian: JPEG lossless, JPEG-LS, RLE all land here.
  OFCondition st = ds->chooseRepresentation(EXS_LittleEndianExplicit, nullptr);
  if (!st.good() || !ds->canWriteXfer(EXS_LittleEndianExplicit))
    throw ImageError(path + ": cannot decode the pixel data (transfer syntax " +
                     std::string(DcmXfer(ff.getDataset()->getOriginalXfer()).getXferName()) +
                     "): " + st.text());
  const size_t per_frame = size_t(m.width) * size_t(m.height);
  std::vector<cv::Mat> frames;
  if (alloc == 16) {
    const Uint16* data = nullptr;
    unsigned long count = 0;
    if (!ds->findAndGetUint16Array(DCM_PixelData, data, &count).good() || !data)
      throw ImageError(path + ": " + tag_label(DCM_PixelData) + ": missing or unreadable");
    if (count < per_frame * size_t(m.frames))
      throw ImageError(path + ": " + tag_label(DCM_PixelData) + ": holds " +
                       std::to_string(count) + " values, fewer than " + size_fields(m) + " = " +
                       std::to_string(per_frame * size_t(m.frames)) +
                       "; the file is truncated or its size tags are wrong");
    for (int f = 0; f < m.frames; ++f) {
      cv::Mat img(m.height, m.width, repr ? CV_16S : CV_16U,
                  const_cast<Uint16*>(data + per_frame * f));
      frames.push_back(img.clone());
    }
  } else {
    const Uint8* data = nullptr;
    unsigned long count = 0;
    if (!ds->findAndGetUint8Array(DCM_PixelData, data, &count).good() || !data)
      throw ImageError(path + ": " + tag_label(DCM_PixelData) + ": missing or unreadable");
    if (count < per_frame * size_t(m.frames))
      throw ImageError(path + ": " + tag_label(DCM_PixelData) + ": holds " +
                       std::to_string(count) + " bytes, fewer than " + size_fields(m) + " = " +
                       std::to_string(per_frame * size_t(m.frames)) +
                       "; the file is truncated or its size tags are wrong");
    for (int f = 0; f < m.frames; ++f) {
      cv::Mat img(m.height, m.width, CV_8U, const_cast<Uint8*>(data + per_frame * f));
      frames.push_back(img.clone());
    }
  }
  if (meta) *meta = m;
  return frames;
}

std::vector<cv::Mat> read_image_frames(const std::string& path, ImageMeta* meta) {
  const ImageFormat format = sniff_image_format(path);
  if (format == ImageFormat::dicom) return read_dicom_frames(path, meta);
  if (const std::string why = unsupported_reason(format); !why.empty()) {
    std::error_code ec;
    if (!std::filesystem::is_regular_file(path, ec))
      throw ImageError(path + ": no such file, or not a regular file");
    throw ImageError(path + ": " + why);
  }
  // The size from the header first: a forged or huge header never reaches the decoder.
  const ImageSize size = read_raster_header(path, format);
  cv::Mat img;
  {
    // imread catches its decoder's exception itself and prints the raw text to std::cerr
    // ("imread_('v.pgm'): can't read data: OpenCV(4.6.0) ...bitstrm.cpp...") before
    // returning an empty Mat: keep that line out of the tools' one-line messages. Image
    // reading is single-threaded (detect_dataset, carm-detect), so the swap is safe.
    std::ostringstream opencv_text;
    struct RestoreCerr {
      std::streambuf* old;
      ~RestoreCerr() { std::cerr.rdbuf(old); }
    } restore{std::cerr.rdbuf(opencv_text.rdbuf())};
    try {
      img = cv::imread(path, cv::IMREAD_ANYDEPTH | cv::IMREAD_ANYCOLOR);
    } catch (const cv::Exception&) {
      img.release();  // OpenCV's assertion text names no file; the message below does
    }
  }
  const char* name = image_format_name(format);
  if (img.empty())
    throw ImageError(path + ": " + name + " pixel data: cannot be decoded (damaged, truncated "
                     "or an unsupported variant of " + name + "); export the image again");
  if (std::uint64_t(img.cols) != size.width || std::uint64_t(img.rows) != size.height)
    throw ImageError(path + ": " + name + " pixel data: decoded as " + std::to_string(img.cols) +
                     " x " + std::to_string(img.rows) + ", not the header's " +
                     std::to_string(size.width) + " x " + std::to_string(size.height) +
                     "; export the image again");
  if (img.channels() == 3)
    cv::cvtColor(img, img, cv::COLOR_BGR2GRAY);
  else if (img.channels() == 4)
    cv::cvtColor(img, img, cv::COLOR_BGRA2GRAY);
  if (meta) {
    *meta = ImageMeta();
    meta->width = img.cols;
    meta->height = img.rows;
    meta->bits_stored = img.depth() == CV_8U ? 8 : 16;
    meta->format = name;
  }
  return {img};
}

void write_png_atomic(const std::string& path, const cv::Mat& image) {
  if (image.empty() || image.channels() != 1 || (image.depth() != CV_8U && image.depth() != CV_16U))
    throw ImageError(path + ": internal: PNG writer needs a non-empty 8 or 16-bit grey image");
  std::vector<unsigned char> buf;
  if (!cv::imencode(".png", image, buf)) throw ImageError(path + ": PNG encoding failed");
  try {
    write_file_atomic(path, std::vector<std::uint8_t>(buf.begin(), buf.end()));
  } catch (const std::runtime_error& e) {
    throw ImageError(e.what());
  }
}

void save_dicom(const std::string& path, const std::vector<cv::Mat>& frames,
                const ImageMeta& meta) {
  register_codecs_once();
  if (frames.empty()) throw ImageError(path + ": internal: DICOM writer given no frame");
  const int rows = frames[0].rows, cols = frames[0].cols;
  for (const cv::Mat& f : frames)
    if (f.empty() || f.type() != CV_16UC1 || f.rows != rows || f.cols != cols)
      throw ImageError(path + ": internal: DICOM writer needs CV_16U grey frames of one size");
  if (rows > 65535 || cols > 65535)
    throw ImageError(path + ": image too large for DICOM Rows/Columns (US)");
  const int bits = meta.bits_stored == 0 ? 16 : meta.bits_stored;
  if (bits < 1 || bits > 16)
    throw ImageError(path + ": bits stored " + std::to_string(bits) + " outside 1..16");
  const bool mono1 = meta.photometric == "MONOCHROME1";
  if (!mono1 && !meta.photometric.empty() && meta.photometric != "MONOCHROME2")
    throw ImageError(path + ": photometric interpretation \"" + meta.photometric +
                     "\" not supported; use MONOCHROME2 or MONOCHROME1");
  const unsigned max_value = (1u << bits) - 1u;

  // Frames back to back, inverted for MONOCHROME1.
  const size_t per_frame = size_t(rows) * size_t(cols);
  std::vector<Uint16> pixels(per_frame * frames.size());
  for (size_t f = 0; f < frames.size(); ++f) {
    double lo = 0, hi = 0;
    cv::minMaxLoc(frames[f], &lo, &hi);
    if (hi > max_value)
      throw ImageError(path + ": frame " + std::to_string(f + 1) + " holds the value " +
                       std::to_string(int(hi)) + ", more than " + std::to_string(bits) +
                       " bits stored allow");
    Uint16* dst = pixels.data() + per_frame * f;
    for (int r = 0; r < rows; ++r) {
      const std::uint16_t* src = frames[f].ptr<std::uint16_t>(r);
      for (int c = 0; c < cols; ++c)
        dst[size_t(r) * cols + c] = Uint16(mono1 ? max_value - src[c] : src[c]);
    }
  }

  DcmFileFormat ff;
  DcmDataset* ds = ff.getDataset();
  char uid[100];
  put(ds, DCM_SOPClassUID, UID_XRayAngiographicImageStorage, path);
  put(ds, DCM_SOPInstanceUID, dcmGenerateUniqueIdentifier(uid, SITE_INSTANCE_UID_ROOT), path);
  put(ds, DCM_StudyInstanceUID, dcmGenerateUniqueIdentifier(uid, SITE_STUDY_UID_ROOT), path);
  put(ds, DCM_SeriesInstanceUID, dcmGenerateUniqueIdentifier(uid, SITE_SERIES_UID_ROOT), path);
  char date[16] = "", tod[16] = "";
  const std::time_t now = std::time(nullptr);
  std::tm tm_utc{};
  if (gmtime_r(&now, &tm_utc)) {
    std::strftime(date, sizeof date, "%Y%m%d", &tm_utc);
    std::strftime(tod, sizeof tod, "%H%M%S", &tm_utc);
  }
  put(ds, DCM_StudyDate, date, path);
  put(ds, DCM_StudyTime, tod, path);
  put(ds, DCM_ContentDate, date, path);
  put(ds, DCM_ContentTime, tod, path);
  put(ds, DCM_Modality, "XA", path);
  // Simulated, so DERIVED; value 3 as the XA image module names a single-plane system
  // (the GE Innova files in shared/data say "SINGLE PLANE").
  put(ds, DCM_ImageType, "DERIVED\\SECONDARY\\SINGLE A", path);
  put(ds, DCM_PatientName, "", path);  // type 2: present, empty (a phantom has no patient)
  put(ds, DCM_PatientID, "", path);
  put(ds, DCM_SeriesNumber, "1", path);
  put(ds, DCM_InstanceNumber, "1", path);
  if (!meta.manufacturer.empty()) put(ds, DCM_Manufacturer, meta.manufacturer, path);
  if (!meta.model.empty()) put(ds, DCM_ManufacturerModelName, meta.model, path);
  if (meta.has_alpha) put(ds, DCM_PositionerPrimaryAngle, decimal_string(meta.alpha_deg), path);
  if (meta.has_beta) put(ds, DCM_PositionerSecondaryAngle, decimal_string(meta.beta_deg), path);
  if (meta.has_sid) put(ds, DCM_DistanceSourceToDetector, decimal_string(meta.sid_mm), path);
  if (meta.has_spacing) {
    const std::string s = decimal_string(meta.pixel_spacing_mm);
    put(ds, DCM_ImagerPixelSpacing, s + "\\" + s, path);  // row\column, square pixels
  }
  put(ds, DCM_SamplesPerPixel, "1", path);
  put(ds, DCM_PhotometricInterpretation, mono1 ? "MONOCHROME1" : "MONOCHROME2", path);
  put(ds, DCM_Rows, std::to_string(rows), path);
  put(ds, DCM_Columns, std::to_string(cols), path);
  put(ds, DCM_BitsAllocated, "16", path);
  put(ds, DCM_BitsStored, std::to_string(bits), path);
  put(ds, DCM_HighBit, std::to_string(bits - 1), path);
  put(ds, DCM_PixelRepresentation, "0", path);
  if (frames.size() > 1) {
    put(ds, DCM_NumberOfFrames, std::to_string(frames.size()), path);
    put(ds, DCM_FrameTime, "1000", path);  // a series of stills: one per second, nominal
    const OFCondition st = ds->putAndInsertTagKey(DCM_FrameIncrementPointer, DCM_FrameTime);
    if (!st.good()) throw ImageError(path + ": cannot set Frame Increment Pointer: " + st.text());
  }
  OFCondition st = ds->putAndInsertUint16Array(DCM_PixelData, pixels.data(),
                                               static_cast<unsigned long>(pixels.size()));
  if (!st.good()) throw ImageError(path + ": cannot set Pixel Data: " + st.text());

  st = ff.saveFile(path.c_str(), EXS_LittleEndianExplicit);
  if (!st.good())
    throw ImageError(path + ": cannot write (" + std::string(st.text()) +
                     "; check the folder exists and is writable)");
}

void write_dicom_atomic(const std::string& path, const std::vector<cv::Mat>& frames,
                        const ImageMeta& meta) {
  try {
    OutputSet out("carm");
    out.output(path, "the DICOM file", "");
    out.check();
    out.write_with(path, [&](const std::string& temp) { save_dicom(temp, frames, meta); });
    out.commit();
  } catch (const OutputPathError& e) {
    throw ImageError(e.what());
  } catch (const OutputWriteError& e) {
    throw ImageError(e.what());
  }
}

}  // namespace carm::fit
