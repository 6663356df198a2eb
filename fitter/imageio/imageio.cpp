#include "imageio/imageio.hpp"

#include <dcmtk/config/osconfig.h>
#include <dcmtk/dcmdata/dcdeftag.h>
#include <dcmtk/dcmdata/dcfilefo.h>
#include <dcmtk/dcmdata/dcrledrg.h>
#include <dcmtk/dcmdata/dcuid.h>
#include <dcmtk/dcmjpeg/djdecode.h>
#include <dcmtk/dcmjpls/djdecode.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <limits>
#include <mutex>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

namespace carm::fit {

namespace {

void register_codecs_once() {
  static std::once_flag once;
  std::call_once(once, [] {
    DJDecoderRegistration::registerCodecs();
    DJLSDecoderRegistration::registerCodecs();
    DcmRLEDecoderRegistration::registerCodecs();
  });
}

bool get_double(DcmItem* ds, const DcmTagKey& key, double* out, unsigned long pos = 0) {
  Float64 v = 0;
  if (!ds->findAndGetFloat64(key, v, pos).good() || !std::isfinite(v)) return false;
  *out = v;
  return true;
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
  Uint16 rows = 0, cols = 0, bits = 0;
  if (!ds->findAndGetUint16(DCM_Rows, rows).good() ||
      !ds->findAndGetUint16(DCM_Columns, cols).good())
    throw ImageError(path + ": no image (Rows (0028,0010) / Columns (0028,0011) missing)");
  m.width = cols;
  m.height = rows;
  ds->findAndGetUint16(DCM_BitsStored, bits);
  m.bits_stored = bits;
  Sint32 frames = 1;
  if (ds->findAndGetSint32(DCM_NumberOfFrames, frames).good() && frames > 0) m.frames = frames;
  m.has_alpha = get_double(ds, DCM_PositionerPrimaryAngle, &m.alpha_deg);
  m.has_beta = get_double(ds, DCM_PositionerSecondaryAngle, &m.beta_deg);
  m.has_sid = get_double(ds, DCM_DistanceSourceToDetector, &m.sid_mm);
  m.has_spacing =
      get_double(ds, DCM_ImagerPixelSpacing, &m.pixel_spacing_mm, 0) && m.pixel_spacing_mm > 0;
  if (!m.has_spacing) m.pixel_spacing_mm = 0;
  m.manufacturer = get_string(ds, DCM_Manufacturer);
  m.model = get_string(ds, DCM_ManufacturerModelName);
  m.photometric = get_string(ds, DCM_PhotometricInterpretation);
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

// The last step of an atomic write: `tmp` becomes `path`, or is removed.
void rename_into_place(const std::string& tmp, const std::string& path) {
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    std::remove(tmp.c_str());
    throw ImageError(path + ": cannot rename the temporary file into place");
  }
}

}  // namespace

bool is_dicom_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  char buf[132];
  if (!in.read(buf, sizeof buf)) return false;
  return buf[128] == 'D' && buf[129] == 'I' && buf[130] == 'C' && buf[131] == 'M';
}

ImageMeta read_dicom_meta(const std::string& path) {
  DcmFileFormat ff;
  register_codecs_once();
  OFCondition st = ff.loadFile(path.c_str(), EXS_Unknown, EGL_noChange, 4096);
  if (!st.good()) throw ImageError(path + ": not a readable DICOM file (" + st.text() + ")");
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
    throw ImageError(path + ": " + std::to_string(spp) +
                     " samples per pixel (0028,0002); only grey images are supported");
  if (alloc != 8 && alloc != 16)
    throw ImageError(path + ": Bits Allocated (0028,0100) = " + std::to_string(alloc) +
                     "; only 8 and 16 are supported");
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
      throw ImageError(path + ": Pixel Data (7FE0,0010) missing or unreadable");
    if (count < per_frame * size_t(m.frames))
      throw ImageError(path + ": Pixel Data holds " + std::to_string(count) +
                       " values, fewer than rows x columns x frames");
    for (int f = 0; f < m.frames; ++f) {
      cv::Mat img(m.height, m.width, repr ? CV_16S : CV_16U,
                  const_cast<Uint16*>(data + per_frame * f));
      frames.push_back(img.clone());
    }
  } else {
    const Uint8* data = nullptr;
    unsigned long count = 0;
    if (!ds->findAndGetUint8Array(DCM_PixelData, data, &count).good() || !data)
      throw ImageError(path + ": Pixel Data (7FE0,0010) missing or unreadable");
    if (count < per_frame * size_t(m.frames))
      throw ImageError(path + ": Pixel Data holds " + std::to_string(count) +
                       " bytes, fewer than rows x columns x frames");
    for (int f = 0; f < m.frames; ++f) {
      cv::Mat img(m.height, m.width, CV_8U, const_cast<Uint8*>(data + per_frame * f));
      frames.push_back(img.clone());
    }
  }
  if (meta) *meta = m;
  return frames;
}

std::vector<cv::Mat> read_image_frames(const std::string& path, ImageMeta* meta) {
  if (is_dicom_file(path)) return read_dicom_frames(path, meta);
  cv::Mat img = cv::imread(path, cv::IMREAD_ANYDEPTH | cv::IMREAD_ANYCOLOR);
  if (img.empty())
    throw ImageError(path +
                     ": cannot read the image (not DICOM with a preamble, and not a "
                     "format OpenCV reads: PNG, TIFF, ...)");
  if (img.channels() == 3)
    cv::cvtColor(img, img, cv::COLOR_BGR2GRAY);
  else if (img.channels() == 4)
    cv::cvtColor(img, img, cv::COLOR_BGRA2GRAY);
  if (meta) {
    *meta = ImageMeta();
    meta->width = img.cols;
    meta->height = img.rows;
    meta->bits_stored = img.depth() == CV_8U ? 8 : 16;
  }
  return {img};
}

GeometryOverride::GeometryOverride()
    : alpha_deg(std::numeric_limits<double>::quiet_NaN()),
      beta_deg(std::numeric_limits<double>::quiet_NaN()),
      sid_mm(std::numeric_limits<double>::quiet_NaN()) {}

void require_geometry(ImageMeta* m, const std::string& path, const GeometryOverride& ov) {
  if (!std::isnan(ov.alpha_deg)) {
    m->alpha_deg = ov.alpha_deg;
    m->has_alpha = true;
  }
  if (!std::isnan(ov.beta_deg)) {
    m->beta_deg = ov.beta_deg;
    m->has_beta = true;
  }
  if (!std::isnan(ov.sid_mm)) {
    m->sid_mm = ov.sid_mm;
    m->has_sid = true;
  }
  if (!m->has_alpha)
    throw ImageError(path +
                     ": Positioner Primary Angle (0018,1510) is missing; supply the "
                     "primary angle (carm-detect --alpha DEG, or \"alpha_deg\" in a dataset "
                     "view naming this image)");
  if (!m->has_beta)
    throw ImageError(path +
                     ": Positioner Secondary Angle (0018,1511) is missing; supply the "
                     "secondary angle (carm-detect --beta DEG, or \"beta_deg\" in a dataset "
                     "view naming this image)");
  if (!m->has_sid || !(m->sid_mm > 0))
    throw ImageError(path +
                     ": Distance Source To Detector (0018,1110) is missing; supply the "
                     "SID (carm-detect --sid MM, or \"sid_mm\" in a dataset view naming "
                     "this image)");
}

void write_png_atomic(const std::string& path, const cv::Mat& image) {
  if (image.empty() || image.channels() != 1 || (image.depth() != CV_8U && image.depth() != CV_16U))
    throw ImageError(path + ": internal: PNG writer needs a non-empty 8 or 16-bit grey image");
  std::vector<unsigned char> buf;
  if (!cv::imencode(".png", image, buf)) throw ImageError(path + ": PNG encoding failed");
  const std::string tmp = path + ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    out.write(reinterpret_cast<const char*>(buf.data()), std::streamsize(buf.size()));
    if (!out.good()) {
      std::remove(tmp.c_str());
      throw ImageError(path + ": cannot write (check the folder exists and is writable)");
    }
  }
  rename_into_place(tmp, path);
}

void write_dicom_atomic(const std::string& path, const std::vector<cv::Mat>& frames,
                        const ImageMeta& meta) {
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

  const std::string tmp = path + ".tmp";
  st = ff.saveFile(tmp.c_str(), EXS_LittleEndianExplicit);
  if (!st.good()) {
    std::remove(tmp.c_str());
    throw ImageError(path + ": cannot write (" + std::string(st.text()) +
                     "; check the folder exists and is writable)");
  }
  rename_into_place(tmp, path);
}

bool has_image_file_name(const std::string& path) {
  std::string e = std::filesystem::path(path).extension().string();
  std::transform(e.begin(), e.end(), e.begin(),
                 [](unsigned char c) { return char(std::tolower(c)); });
  return e == ".png" || e == ".tif" || e == ".tiff" || e == ".dcm" || e == ".pgm" || e.empty();
}

}  // namespace carm::fit
