// carm-diff's computation: where and by how much two models of one C-arm disagree.
//
// At each console read-out (alpha, beta, SID) of a grid over the two models' common
// domain, the pixel difference is the distance between the projections by A and by B of
// each point of a lattice around A's isocentre: 5 x 5 x 5 points spanning +-100 mm along
// A's world axes, as for the error against truth (truth/truth.hpp). A cell's figures are
// the mean and the max over the lattice; mm at the isocentre = px * d / f with A's source
// distance d and focal length f at that read-out (tools/carm_check/model_file.hpp).
//
// The two models' worlds are their phantoms' frames, which differ between calibrations.
// By default B's world is first aligned to A's by the one rigid transform that best
// explains A's projections with B's (tools/carm_check/board_pose.hpp, over every grid view
// and lattice point); what remains is the disagreement no placement of the world removes.
// `align = false` compares the models in one frame (copies of one calibration).
#pragma once

#include "board_pose.hpp"
#include "model_file.hpp"

#include <stdexcept>
#include <string>
#include <vector>

namespace carm::fit {

struct DiffOptions {
  int n_alpha = 13, n_beta = 13;  // grid over the common (alpha, beta) range
  std::vector<double> sids;       // empty: 3 SIDs over the common range (1 if it is a point)
  bool align = true;
};

struct DiffCell {
  double alpha_deg = 0, beta_deg = 0, sid_mm = 0;
  bool answered = false;  // both models answer here (a per-view model may not at every SID)
  double mean_px = 0, max_px = 0, max_mm = 0;
};

struct DiffSheet {
  double sid_mm = 0;
  std::vector<double> alphas, betas;
  std::vector<DiffCell> cells;  // alpha-major: cells[i * betas.size() + j]
};

struct ModelDiff {
  double alpha_min_deg = 0, alpha_max_deg = 0, beta_min_deg = 0, beta_max_deg = 0;
  double sid_min_mm = 0, sid_max_mm = 0;  // the common domain
  std::string a_kind, b_kind;             // ModelFile::kind_name()
  Vec3 isocentre = Vec3::Zero();          // A's, A's world
  bool aligned = false;
  RigidPose a_to_b;          // A's world -> B's world (identity when not aligned)
  double rms_px = 0;         // over every lattice point of every answered cell, after alignment
  std::vector<DiffSheet> sheets;
  std::size_t n_cells = 0;   // answered
  double mean_px = 0;        // mean over the answered cells of each cell's mean
  double max_px = 0, max_mm = 0;
  DiffCell worst;            // the cell of max_px
};

// The models cannot be compared: different image sizes, no common domain, no read-out
// both answer. The message names both files and what differs. carm-diff exits 1.
struct DiffRefusal : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// Throws DiffRefusal as above; std::invalid_argument for a grid of fewer than 1 x 1.
ModelDiff diff_models(const ModelFile& a, const ModelFile& b, const DiffOptions& opt);

}  // namespace carm::fit
