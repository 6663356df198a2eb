// Small DICOM files for the imageio tests: written by carm's writer, then edited with DCMTK
// directly, so that a tag's state (missing, empty, invalid) is set by code the reader does
// not share.
#pragma once

#include <dcmtk/config/osconfig.h>
#include <dcmtk/dcmdata/dcdeftag.h>
#include <dcmtk/dcmdata/dcfilefo.h>
#include <gtest/gtest.h>

#include <cstdint>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "imageio/imageio.hpp"

namespace carm::fit::test {

inline ImageMeta xa_meta() {
  ImageMeta m;
  m.bits_stored = 12;
  m.has_alpha = m.has_beta = m.has_sid = m.has_spacing = true;
  m.alpha_deg = 20;
  m.beta_deg = -10;
  m.sid_mm = 1000;
  m.pixel_spacing_mm = 0.4;
  return m;
}

inline cv::Mat ramp(int rows, int cols) {
  cv::Mat f(rows, cols, CV_16U);
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c) f.at<std::uint16_t>(r, c) = std::uint16_t((r * 31 + c * 7) % 4096);
  return f;
}

// A small XA file from carm's writer.
inline std::string write_xa(const std::string& path, const ImageMeta& m = xa_meta()) {
  write_dicom_atomic(path, {ramp(24, 32)}, m);
  return path;
}

// Edits a DICOM file with DCMTK: each (tag, value) is put as a string, or deleted when
// the value is nullptr. The file is saved in `xfer` (EXS_Unknown: its own transfer syntax,
// so a JPEG-lossless console file keeps its compressed pixels).
struct TagEdit {
  DcmTagKey key;
  const char* value;
};
inline void edit_dicom(const std::string& path, const std::vector<TagEdit>& edits,
                       E_TransferSyntax xfer = EXS_LittleEndianExplicit) {
  DcmFileFormat ff;
  ASSERT_TRUE(ff.loadFile(path.c_str()).good());
  ff.loadAllDataIntoMemory();
  DcmDataset* ds = ff.getDataset();
  for (const TagEdit& e : edits) {
    if (e.value)
      ASSERT_TRUE(ds->putAndInsertString(e.key, e.value).good());
    else
      ds->findAndDeleteElement(e.key);
  }
  ASSERT_TRUE(ff.saveFile(path.c_str(), xfer).good());
}

}  // namespace carm::fit::test
