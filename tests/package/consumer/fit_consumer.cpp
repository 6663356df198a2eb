// A user's calibration program on the installed library: reads a dataset, calibrates it
// (M2, no flex), writes the blob, loads that file with the runtime and checks it against
// data the fit never saw. Simulates nothing; the dataset and its held-out views come from
// files (run_fit_consumer.cmake writes them with carm-sim).
//
// usage: fit_consumer DATASET.json HOLDOUT.json OUT.carm
// Passes (exit 0) when
//  - the runtime's P at every calibrated view equals the fitter's reference evaluation of
//    the same model (relative 1e-9: the blob carries binary64, the two evaluate the same
//    formulas in the same precision);
//  - the held-out views' points, projected through the runtime, land within kHoldoutRmsPx
//    of where the dataset says they are (the simulator's noise is 0.1 px per axis, so a
//    right model gives about 0.14 px).
#include "carm/carm.h"
#include "carm/fit/blob/blob.hpp"
#include "carm/fit/board/board.hpp"
#include "carm/fit/calib/calibrate.hpp"
#include "carm/fit/dataset/dataset.hpp"
#include "carm/fit/detect/detect.hpp"
#include "carm/fit/model/model.hpp"

#include <cmath>
#include <cstdio>
#include <exception>
#include <fstream>
#include <iterator>
#include <stdexcept>
#include <string>
#include <vector>

namespace {

constexpr double kHoldoutRmsPx = 0.3;  // about twice the noise floor of the held-out points
constexpr double kSameP = 1e-9;        // relative, runtime against reference_eval

std::vector<unsigned char> read_file(const char* path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

}  // namespace

int main(int argc, char** argv) {
  using namespace carm::fit;
  if (argc != 4) {
    std::fprintf(stderr, "usage: fit_consumer DATASET.json HOLDOUT.json OUT.carm\n");
    return 2;
  }
  try {
    const Dataset data = read_dataset(argv[1]);
    const Dataset holdout = read_dataset(argv[2]);
    FitOptions opt;
    opt.kind = ModelKind::M2;
    opt.flex_auto = false;
    const FitResult fit = calibrate(data, opt);
    const std::vector<std::uint8_t> bytes = encode_blob(fit.model);
    {
      std::ofstream out(argv[3], std::ios::binary);
      out.write(reinterpret_cast<const char*>(bytes.data()),
                static_cast<std::streamsize>(bytes.size()));
      if (!out) throw std::runtime_error(std::string(argv[3]) + ": cannot write");
    }

    static carm_model rt;  // large: off the stack
    const std::vector<unsigned char> file = read_file(argv[3]);
    const carm_status loaded = carm_load(&rt, file.data(), file.size(), nullptr);
    if (loaded != CARM_OK) {
      std::fprintf(stderr, "fit_consumer: the runtime refuses %s: %s\n", argv[3],
                   carm_status_name(loaded));
      return 1;
    }

    double worst_rel = 0;
    for (const DatasetView& v : data.views) {
      carm_pose pose;
      Pose ref;
      if (carm_eval(&rt, v.alpha_deg, v.beta_deg, v.sid_mm, &pose) != CARM_OK ||
          reference_eval(fit.model, v.alpha_deg, v.beta_deg, v.sid_mm, &ref) != EvalStatus::Ok) {
        std::fprintf(stderr, "fit_consumer: no answer at calibrated view (%g, %g, %g)\n",
                     v.alpha_deg, v.beta_deg, v.sid_mm);
        return 1;
      }
      const double scale = ref.P.norm();
      for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 4; ++j)
          worst_rel = std::fmax(worst_rel, std::fabs(pose.P[i][j] - ref.P(i, j)) / scale);
    }

    double sum_sq = 0;
    long n = 0;
    for (const DatasetView& v : holdout.views) {
      carm_pose pose;
      if (carm_eval(&rt, v.alpha_deg, v.beta_deg, v.sid_mm, &pose) != CARM_OK) {
        std::fprintf(stderr, "fit_consumer: no answer at held-out view (%g, %g, %g)\n",
                     v.alpha_deg, v.beta_deg, v.sid_mm);
        return 1;
      }
      for (const ImagePoint& p : v.points) {
        const Eigen::Vector3d& X = holdout.phantom.at(p.id);
        const double Xw[3] = {X.x(), X.y(), X.z()};
        double uv[2];
        if (carm_project(&pose, Xw, uv) != CARM_OK) return 1;
        sum_sq += (uv[0] - p.u) * (uv[0] - p.u) + (uv[1] - p.v) * (uv[1] - p.v);
        ++n;
      }
    }
    const double holdout_rms = n ? std::sqrt(sum_sq / n) : INFINITY;
    // The board and detect parts link too (their objects are in the same archive).
    const Board board = default_board();
    std::printf("fit_consumer: M2 on %zu views, %d points: fit rms %.3f px; blob %zu bytes, "
                "loaded by carm %s; runtime vs reference P: %.2e; %zu held-out views, %ld "
                "points: rms %.3f px; default board: %zu points\n",
                data.views.size(), fit.n_points, fit.rms_px, bytes.size(),
                carm_version_string(), worst_rel, holdout.views.size(), n, holdout_rms,
                board.points.size());
    const bool ok = worst_rel <= kSameP && holdout_rms <= kHoldoutRmsPx && n > 0;
    if (!ok) std::fprintf(stderr, "fit_consumer: FAILED (limits %.0e and %.2f px)\n", kSameP,
                          kHoldoutRmsPx);
    return ok ? 0 : 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "fit_consumer: %s\n", e.what());
    return 1;
  }
}
