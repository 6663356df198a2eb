// The console read-outs to export: a file of "alpha beta sid" lines or a grid, each checked
// by name against a C-arm's physical ranges (dataset/physical_ranges.hpp) before the model
// is asked anything.
#pragma once

#include <cstddef>
#include <stdexcept>
#include <string>
#include <vector>

namespace carm::exporter {

struct Readout {
  double alpha_deg = 0, beta_deg = 0, sid_mm = 0;
  std::string where;  // "traj.txt:12" or "--grid point 7 (alpha=..., beta=..., sid=...)"
};

// A trajectory that cannot be read: the message names the file and line (or the --grid
// item) and says what is expected. carm-export exits 1.
struct TrajectoryError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// A --grid text that is not "alpha=SPEC,beta=SPEC,sid=SPEC": a usage error (exit 2).
struct GridSyntaxError : std::invalid_argument {
  using std::invalid_argument::invalid_argument;
};

constexpr std::size_t kMaxReadouts = 1000000;  // more is a mistake (a step of 0.0001 deg)

// Lines "alpha beta sid" (degrees, degrees, mm), separated by blanks or commas; '#' starts
// a comment (whole line or trailing); blank lines are skipped. Throws TrajectoryError.
std::vector<Readout> read_trajectory_file(const std::string& path);

// "alpha=-60:60:5,beta=-30:30:10,sid=1000": each of alpha, beta, sid once, as a value or
// START:STOP:STEP (STEP > 0, STOP >= START, STOP included when it lies on the grid).
// Order: sid outermost, then beta, alpha fastest (a sweep in alpha per beta). Throws
// GridSyntaxError for bad syntax and TrajectoryError for values outside the ranges.
std::vector<Readout> grid_trajectory(const std::string& spec);

}  // namespace carm::exporter
