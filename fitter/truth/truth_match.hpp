// Does a truth file belong to a dataset? carm-fit --truth judges a model against the
// truth's matrices; a truth file of another C-arm or another run would give a meaningless
// "truth error" (today: "truth mean 97 px" and nothing else), so it is refused first.
#pragma once

#include "dataset/dataset.hpp"
#include "truth/truth.hpp"

#include <string>

namespace carm::fit {

// A view whose points the truth's matrix misses by more than this median distance (px)
// does not belong to the truth. Detection noise is ~0.1 px, an uncorrected image
// intensifier a few px; another C-arm's matrices miss by tens to hundreds (docs/model.md).
constexpr double kTruthMismatchPx = 10.0;

// Throws TruthFileError naming `truth_path` and the first mismatching view when the truth's
// views are not parallel to the dataset's (count, angles, SID, setup), or when the truth's
// matrix of a view projects the dataset's phantom points (of known id) more than
// kTruthMismatchPx (median) from that view's image points.
void check_truth_matches(const Dataset& data, const Truth& truth, const std::string& truth_path);

}  // namespace carm::fit
