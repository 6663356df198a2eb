// carm-bench-beads3d: the 3-D bead phantom's labelling and what it gives the fit
// (docs/detection.md, "3-D bead phantoms"; bench/RESULTS.md, "3-D bead phantoms").
//   labels    match_beads_3d on blob lists projected by tools/sim's true cameras (random
//             C-arms, alpha +-40, beta +-50, SID 900-1200) under noise, drops, spurious and
//             merged blobs, partial windows and mirrored read-outs: views labelled /
//             refused, labels right / wrong, the time per view
//   m1        carm M1 on the labelled blobs of the paper's 56 views (default C-arm, SID
//             1000, 0.1 px noise), against M1 on the same blobs with their true ids (the
//             baseline in the same run): mean error against truth and the ratio
//   images    the same 56 views rendered (tools/xray_sim render_beads: flat panel, 20000
//             quanta, blur 0.4 + 0.5 px, supersampling 3), detect_volume_view (blob detector
//             + labeller): views labelled, labels wrong, bias and RMS of the centres against
//             the true projections, then M1 on them against truth, beside M1 on the exact
//             projections with 0.1 px noise (the m1 section's baseline)
// Usage: carm-bench-beads3d [--views N] [--no-images]
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <map>
#include <string>

#include "bead_views.hpp"
#include "board/bead_volume.hpp"
#include "calib/calibrate.hpp"
#include "detect/bead_match3d.hpp"
#include "detect/volume_view.hpp"
#include "sim/sim.hpp"
#include "truth/truth.hpp"
#include "xray_sim/beads_render.hpp"

using namespace carm::fit;
using carm::fit::testing::BeadPerturb;
using carm::fit::testing::BeadView;
using carm::fit::testing::hint_of;
using carm::fit::testing::synth_bead_view;

namespace {

double now_s() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

// A refusal's reason with its numbers as N, cut at 70 characters: one row per kind.
std::string reason_kind(const std::string& reason) {
  std::string k;
  for (char c : reason.substr(0, 70)) {
    const bool digit = c >= '0' && c <= '9';
    if (!digit) k += c;
    else if (k.empty() || k.back() != 'N') k += 'N';
  }
  return k;
}

void labels(int n_views) {
  const BeadPhantom ph = default_volume_phantom();
  struct Case {
    const char* name;
    BeadPerturb pp;
  };
  std::vector<Case> cases(8);
  cases[0].name = "0.05 px";
  cases[0].pp.noise_px = 0.05;
  cases[1].name = "0.2 px";
  cases[1].pp.noise_px = 0.2;
  cases[2].name = "0.1 px, 30 % dropped";
  cases[2].pp.drop = 0.3;
  cases[3].name = "0.1 px, 6 spurious";
  cases[3].pp.spurious = 6;
  cases[4].name = "0.1 px, 2 merged";
  cases[4].pp.merged = 2;
  cases[5].name = "0.1 px, 60 % window";
  cases[5].pp.crop = 0.6;
  cases[6].name = "0.1 px, mirrored";
  cases[6].pp.mirror = true;
  cases[7].name = "all at once";
  cases[7].pp.noise_px = 0.15, cases[7].pp.drop = 0.15, cases[7].pp.spurious = 3;
  cases[7].pp.merged = 1, cases[7].pp.crop = 0.75;
  std::printf("== labels: %d views per case, random C-arms, alpha +-40, beta +-50, SID 900-1200\n",
              n_views);
  std::printf("%-22s %6s %8s %9s %8s %8s %7s %9s %8s\n", "case", "views", "anchors", "labelled",
              "refused", "labels", "wrong", "uncertain", "ms/view");
  SimRng rng(2028);
  for (const Case& c : cases) {
    int with_anchors = 0, labelled = 0, refused = 0, n_labels = 0, wrong = 0, uncertain = 0;
    std::map<std::string, int> why;
    double t = 0;
    for (int i = 0; i < n_views; ++i) {
      const SimCarm carm = i % 4 == 0 ? default_carm() : random_carm(std::uint64_t(1000 + i));
      const double a = rng.uniform(-40, 40), b = rng.uniform(-50, 50), sid = rng.uniform(900, 1200);
      const BeadView v = synth_bead_view(carm, a, b, sid, ph, c.pp, rng);
      const double t0 = now_s();
      const BeadMatch3d m = match_beads_3d(v.blobs, ph, hint_of(carm, sid));
      t += now_s() - t0;
      with_anchors += v.anchors_in;
      if (!m.ok) {
        ++refused;
        ++why[reason_kind(m.reason)];
        continue;
      }
      ++labelled;
      n_labels += int(m.labels.size());
      uncertain += int(m.uncertain_ids.size());
      for (const BeadLabel& l : m.labels) wrong += v.truth[l.blob] != l.bead_id;
      wrong += m.mirrored != c.pp.mirror;  // a wrong read-out flag counts as a wrong view
    }
    std::printf("%-22s %6d %8d %9d %8d %8d %7d %9d %8.2f\n", c.name, n_views, with_anchors,
                labelled, refused, n_labels, wrong, uncertain, 1e3 * t / n_views);
    for (const auto& w : why) std::printf("    refused %4d: %s...\n", w.second, w.first.c_str());
  }
  std::printf("\n");
}

// M1 on `d` and its mean error against the simulator's truth at the calibrated views, on
// the 5x5x5 +-100 mm lattice around the views' common centre; the line ends with the ratio to
// `base` when given. Returns the mean error.
double fit_m1(const char* name, const Dataset& d, const SimCarm& carm, double base) {
  std::vector<Ray> rays;
  std::vector<ViewKey> cal;
  std::size_t pts = 0;
  for (const DatasetView& v : d.views) {
    rays.push_back(central_ray(carm.P(v.alpha_deg, v.beta_deg, v.sid_mm)));
    cal.push_back({v.alpha_deg, v.beta_deg, v.sid_mm});
    pts += v.points.size();
  }
  FitOptions fo;
  fo.kind = ModelKind::M1;
  const FitResult r = calibrate(d, fo);
  const TruthSummary s = model_truth_error(
      r.model, cal, [&carm](double a, double b, double sd) { return carm.P(a, b, sd); },
      lattice_around(rays_centre(rays)));
  std::printf("%-30s %2zu views %4zu points  rms %.4f px  vs truth mean %.4f px  worst view %.4f px",
              name, d.views.size(), pts, r.rms_px, s.mean_px, s.worst_view_mean_px);
  if (base > 0) std::printf("  ratio %.3f", s.mean_px / base);
  std::printf("\n");
  for (const std::string& n : r.notes)
    if (n.rfind("init: read-out", 0) == 0) std::printf("    %s\n", n.c_str());
  return s.mean_px;
}

Dataset empty_dataset(const SimCarm& carm, const BeadPhantom& ph) {
  Dataset d;
  d.width = carm.width, d.height = carm.height, d.pixel_spacing_mm = carm.pixel_pitch_mm;
  d.phantom = bead_points(ph);
  d.phantom_name = ph.name;
  return d;
}

double m1() {
  const BeadPhantom ph = default_volume_phantom();
  const SimCarm carm = default_carm();
  const double sid = 1000;
  SimRng rng(2029);
  Dataset labelled = empty_dataset(carm, ph), truth_ids = labelled;
  int refused = 0, wrong = 0;
  BeadPerturb pp;
  pp.noise_px = 0.1;
  for (const Orientation& o : paper_grid()) {
    const BeadView v = synth_bead_view(carm, o.alpha_deg, o.beta_deg, sid, ph, pp, rng);
    DatasetView dl, dt;
    dl.alpha_deg = dt.alpha_deg = o.alpha_deg, dl.beta_deg = dt.beta_deg = o.beta_deg;
    dl.sid_mm = dt.sid_mm = sid;
    for (std::size_t i = 0; i < v.blobs.size(); ++i)
      if (v.truth[i] >= 0) dt.points.push_back({v.truth[i], v.blobs[i].u, v.blobs[i].v});
    const BeadMatch3d m = match_beads_3d(v.blobs, ph, hint_of(carm, sid));
    if (m.ok) {
      for (const BeadLabel& l : m.labels) {
        dl.points.push_back({l.bead_id, v.blobs[l.blob].u, v.blobs[l.blob].v});
        wrong += v.truth[l.blob] != l.bead_id;
      }
      labelled.views.push_back(dl);
    } else {
      ++refused;
    }
    truth_ids.views.push_back(dt);
  }
  std::printf("== m1: default C-arm, paper grid, SID 1000, 0.1 px; error vs truth on the 5x5x5 "
              "+-100 mm lattice\n");
  std::printf("labelling: %zu of 56 views labelled, %d refused, %d wrong labels\n",
              labelled.views.size(), refused, wrong);
  const double base = fit_m1("M1, true ids (baseline)", truth_ids, carm, 0);
  fit_m1("M1, match_beads_3d labels", labelled, carm, base);
  // The same views read out mirrored: labelled (and flagged), and the fit's read-out check
  // must refuse them (fitter/init/readout_checks.hpp).
  Dataset mirrored = empty_dataset(carm, ph);
  int flagged = 0;
  pp.mirror = true;
  for (const Orientation& o : paper_grid()) {
    const BeadView v = synth_bead_view(carm, o.alpha_deg, o.beta_deg, sid, ph, pp, rng);
    const BeadMatch3d m = match_beads_3d(v.blobs, ph, hint_of(carm, sid));
    if (!m.ok) continue;
    flagged += m.mirrored;
    DatasetView dv;
    dv.alpha_deg = o.alpha_deg, dv.beta_deg = o.beta_deg, dv.sid_mm = sid;
    for (const BeadLabel& l : m.labels) dv.points.push_back({l.bead_id, v.blobs[l.blob].u, v.blobs[l.blob].v});
    mirrored.views.push_back(dv);
  }
  std::printf("mirrored read-out: %zu of 56 views labelled, %d flagged mirrored; carm M1: ",
              mirrored.views.size(), flagged);
  try {
    FitOptions fo;
    fo.kind = ModelKind::M1;
    calibrate(mirrored, fo);
    std::printf("fitted (NOT refused)\n");
  } catch (const std::exception& e) {
    std::printf("refused: %.160s...\n", e.what());
  }
  std::printf("\n");
  return base;
}

void images(double base) {
  const BeadPhantom ph = default_volume_phantom();
  const SimCarm carm = default_carm();
  const double sid = 1000;
  XrayOptions xo;
  BeadViewHint hint = hint_of(carm, sid);
  VolumeViewOptions vo;
  Dataset d = empty_dataset(carm, ph);
  int labelled = 0, wrong = 0, n_points = 0;
  double sum_u = 0, sum_v = 0, ss = 0, worst_bias = 0, t_render = 0, t_detect = 0;
  std::map<std::string, int> why;
  std::uint64_t seed = 1000;
  for (const Orientation& o : paper_grid()) {
    const Mat34 P = carm.P(o.alpha_deg, o.beta_deg, sid);
    xo.seed = seed++;
    double t0 = now_s();
    const cv::Mat img = render_beads(ph, P, xo);
    t_render += now_s() - t0;
    t0 = now_s();
    const VolumeViewDetection det = detect_volume_view(img, ph, hint, vo);
    t_detect += now_s() - t0;
    if (!det.view.ok) {
      ++why[reason_kind(det.view.reason)];
      continue;
    }
    ++labelled;
    DatasetView dv;
    dv.alpha_deg = o.alpha_deg, dv.beta_deg = o.beta_deg, dv.sid_mm = sid;
    double bu = 0, bv = 0;
    int n = 0;
    for (const DetectedPoint& p : det.view.points) {
      Eigen::Vector2d truth;
      project(P, d.phantom.at(p.id), &truth);
      // Wrong: another bead's projection is nearer, or the point is > 1 px off its own.
      bool nearer = false;
      for (const auto& q : d.phantom) {
        Eigen::Vector2d t2;
        if (q.first != p.id && project(P, q.second, &t2) &&
            (t2 - Eigen::Vector2d(p.u, p.v)).norm() < (truth - Eigen::Vector2d(p.u, p.v)).norm())
          nearer = true;
      }
      const double eu = p.u - truth.x(), ev = p.v - truth.y();
      if (nearer || std::hypot(eu, ev) > 1.0) {
        ++wrong;
        continue;
      }
      bu += eu, bv += ev, ss += eu * eu + ev * ev, ++n;
      dv.points.push_back({p.id, p.u, p.v});
    }
    sum_u += bu, sum_v += bv, n_points += n;
    worst_bias = std::max(worst_bias, std::hypot(bu / std::max(n, 1), bv / std::max(n, 1)));
    d.views.push_back(dv);
  }
  std::printf("== images: default C-arm, paper grid, SID 1000, flat panel, 20000 quanta, "
              "supersampling 3\n");
  std::printf("views labelled %d of 56, points %d, wrong %d; bias (%.4f, %.4f) px, largest "
              "per-view |bias| %.4f px, rms %.4f px per axis; render %.0f ms, detect %.0f ms "
              "per view\n",
              labelled, n_points, wrong, sum_u / std::max(n_points, 1), sum_v / std::max(n_points, 1),
              worst_bias, std::sqrt(ss / std::max(1, 2 * n_points)), 1e3 * t_render / 56,
              1e3 * t_detect / 56);
  for (const auto& w : why) std::printf("    refused %d: %s\n", w.second, w.first.c_str());
  if (labelled >= 10) fit_m1("M1, rendered and detected", d, carm, base);
  std::printf("\n");
}

}  // namespace

int main(int argc, char** argv) {
  int n_views = 200;
  bool with_images = true;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--no-images")) {
      with_images = false;
    } else if (!std::strcmp(argv[i], "--views") && i + 1 < argc) {
      n_views = std::atoi(argv[++i]);
    } else {
      std::fprintf(stderr, "usage: carm-bench-beads3d [--views N] [--no-images]\n");
      return 2;
    }
  }
  if (n_views < 1) {
    std::fprintf(stderr, "carm-bench-beads3d: --views must be >= 1\n");
    return 2;
  }
  labels(n_views);
  const double base = m1();
  if (with_images) images(base);
  return 0;
}
