// A real C-arm's calibrated geometry as a carm dataset: reads a CONRAD "projtable version 3"
// file (one calibrated 3x4 projection matrix per view, with the console's primary and
// secondary angles), and projects a virtual phantom through each real matrix, so that the
// fitter can be judged against geometry our code did not produce (docs/realdata.md).
//
// The CONRAD matrices are mirror images (det P(:, 1:3) < 0 with points in front at w > 0):
// no K = [f 0 u0; 0 f v0; 0 0 1] with f > 0 times a rotation expresses them. Everything
// here works in the left-right flipped image u' = (W - 1) - u, i.e. with F * P, which is a
// proper camera; the dataset and the truth are both in that flipped image.
#pragma once

#include "dataset/dataset.hpp"
#include "model/model.hpp"

#include <cstdint>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

namespace carm::fit {

struct ProjTableView {
  int number = 0;  // the file's "@ n"
  double primary_deg = 0, secondary_deg = 0;
  Mat34 P = Mat34::Zero();  // as in the file (mirrored)
};

struct ProjTable {
  std::string path;
  int version = 0;
  std::string date;  // the file's second line
  std::vector<ProjTableView> views;
};

struct ProjTableError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// Throws ProjTableError naming the file, the line and what is wrong.
ProjTable read_projtable(const std::string& path);

// F * P with F: u' = (width - 1) - u; an involution (applying it twice gives P back).
Mat34 flip_u(const Mat34& P, int width);

// P = s K [R | t] with K upper triangular, K(2,2) = 1, R a rotation; for a proper camera
// (det P(:, 1:3) > 0 once scaled so that points in front have w > 0).
struct Decomposed {
  Mat3 K = Mat3::Identity(), R = Mat3::Identity();
  Vec3 t = Vec3::Zero();
  Vec3 source_w = Vec3::Zero();  // camera centre in world mm
  double fx = 0, fy = 0, skew = 0, u0 = 0, v0 = 0;
};
// Throws ProjTableError when P is mirrored or singular.
Decomposed decompose(const Mat34& P);

struct ImportOptions {
  // "lattice" (3-D, default, in the table's world) or "board" (the paper's, in Z = 0 of its
  // own frame, which becomes the world: dataset, truth and isocentre are then in the
  // board's frame; the board is centred at the isocentre, parallel to the detector of the
  // view nearest to board_facing_deg).
  std::string phantom = "lattice";
  double board_facing_deg = std::numeric_limits<double>::quiet_NaN();  // NaN: the part's middle
  int lattice_n = 6;
  double lattice_pitch_mm = 32.0;   // 6 x 32 mm: +-80 mm, (nearly) inside the field everywhere
  double pixel_spacing_mm = 0.308;  // the Artis detector's pitch (the CONRAD file does not say)
  int width = 1240, height = 960;
  double sid_mm = 0;          // console SID written to every view; <= 0: median f * pitch
  // A part of the sweep: only the views whose written (unwrapped, centred) primary lies
  // in [primary_lo_deg, primary_hi_deg] are imported; the default takes the whole run.
  // The run's centring, isocentre, SID and constant secondary stay those of the whole run,
  // so a part's views carry the same read-outs as in a whole-run import.
  double primary_lo_deg = -360, primary_hi_deg = 360;
  int stride = 8;             // every stride-th view of the part goes into the dataset...
  int offset = 0;             // ...starting at this index in the part; the others are held out
  double noise_px = 0.0;      // Gaussian pixel noise, sigma
  std::uint64_t seed = 1;
  // The console read-outs written to the dataset. The file's primary angle wraps at +-180
  // (the run crosses it); it is unwrapped to a continuous sweep, then moved by a multiple of
  // 360 so that the sweep's midpoint lies in (-180, 180] (a rotation by alpha + 360 is the
  // same rotation, but the principal-point polynomials need continuous angles).
  // The file's secondary drifts smoothly by ~0.9 deg over the run (it is derived from the
  // calibrated matrices); a console holds one secondary for a rotational run.
  // "constant": every view gets the table's mean secondary rounded to 0.1 deg (the default);
  // "file": the file's per-view value; "round": the file's value rounded to 0.1 deg per view
  // (as a console that reports the drifting angle at its display resolution would).
  std::string secondary = "constant";
  void validate() const;      // throws std::invalid_argument naming the option
};

struct ImportTruthView {
  int table_index = 0;  // index into ProjTable::views (consecutive views differ by 1)
  double alpha_deg = 0, beta_deg = 0, sid_mm = 0;
  Mat34 P = Mat34::Zero();  // flipped, proper, scaled so that P(2, 3) = 1
  Decomposed dec;
};

struct Imported {
  ImportOptions options;  // as given; written to the truth file (the noise seed with it)
  Dataset data;
  std::vector<ImportTruthView> calibrated;  // parallel to data.views
  std::vector<ImportTruthView> holdout;     // the part's other views, in table order
  Vec3 isocentre = Vec3::Zero();            // the point nearest to all central rays
  Mat4 world_from_board = Mat4::Identity();  // the board's pose in the table's world (board)
  double secondary_written_deg = 0;  // with secondary "constant"
  double sid_median_mm = 0, sid_min_mm = 0, sid_max_mm = 0;  // f * pitch over the run
};

Imported import_projtable(const ProjTable& table, const ImportOptions& opt);

// The truth file in the format of fitter/truth (read_truth_json): "views" parallel to the
// dataset, "holdout" the other views, with P, f_px, u0_px, v0_px.
std::string imported_truth_json(const Imported& imp, const ProjTable& table);

}  // namespace carm::fit
