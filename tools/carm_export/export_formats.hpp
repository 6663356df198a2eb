// The four output formats of carm-export, each from the runtime's poses (docs/export.md):
//   csv        one line per read-out: alpha, beta, sid, the 12 entries of P, flags
//   json       the same as one document, one view object per line
//   projtable  CONRAD's "projtable version 3", mirrored in u as CONRAD's Artis table is
//              (what carm-import-projtable reads)
//   rtk        RTK's ThreeDCircularProjectionGeometry XML (rtk_geometry.hpp)
#pragma once

#include "carm/carm.h"
#include "carm_export/trajectory.hpp"

#include <string>
#include <vector>

namespace carm::exporter {

struct ExportView {
  Readout readout;
  carm_pose pose{};  // carm_eval's answer at readout
};

// What every format records about the model.
struct ModelSummary {
  std::string path;
  std::string kind;  // "m1", "m2", "m3", "dumay", "per-view"
  int width = 0, height = 0;
  double pixel_pitch_mm = 0;
  unsigned readout = CARM_READOUT_PROPER;  // carm_info.readout: the poses' K, P are F K, F P
};

// The pose of the proper camera behind a pose of a model with read-out `readout`
// (carm_info.readout): K and P flipped back (the flip is its own inverse); R, t, source and
// detector centre are already the proper camera's.
carm_pose proper_pose(const carm_pose& pose, unsigned readout, int width, int height);

std::string export_csv(const std::vector<ExportView>& views);
std::string export_json(const std::vector<ExportView>& views, const ModelSummary& model);
// `date` fills the table's date line (CONRAD writes the run's date there).
std::string export_projtable(const std::vector<ExportView>& views, const ModelSummary& model,
                             const std::string& date);
// Throws RtkRepresentationError for a view that RTK cannot hold exactly. square_pixels_px
// > 0: a view with skew or non-square pixels is exported as the nearest square-pixel camera
// (rtk_geometry.hpp) when that moves its image points by at most this many px (refused
// above), and the file says so.
std::string export_rtk(const std::vector<ExportView>& views, const ModelSummary& model,
                       double square_pixels_px = 0);

// P of a pose scaled for CONRAD: the proper camera's P (proper_pose) mirrored in u
// (u' = W - 1 - u), then divided by P(2, 3) when the world origin is in front of the source
// (P(2, 3) > 0, CONRAD's own habit), otherwise by the norm of the depth row. Points in front
// keep w > 0. So a model of a detector read out mirrored in u, as the Artis is, gives its
// own P, the camera of its images as read out, and carm-import-projtable, which flips every
// table, always gets the proper camera back.
void projtable_matrix(const carm_pose& pose, const ModelSummary& model, double out[3][4]);

}  // namespace carm::exporter
