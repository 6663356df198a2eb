// The fitter against a real C-arm: the 494 calibrated projection matrices of a Siemens
// Artis-class rotational run (CONRAD, Maier et al. 2013). A virtual lattice phantom is
// projected through every 8th real matrix; the models are fitted to those views and judged
// against the real matrices, at the calibrated views (M1, per-view) and at the 432 views
// the fit never saw (M2, Dumay). The bounds are the measured figures (docs/realdata.md)
// with margin.
#include <gtest/gtest.h>

#include <Eigen/LU>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>

#include "calib/calibrate.hpp"
#include "import_projtable/projtable.hpp"
#include "shared_table.hpp"
#include "truth/truth.hpp"

using namespace carm::fit;

namespace {

// The real camera at a console read-out: every primary angle of the run is distinct.
TrueCamera real_camera(const Imported& imp) {
  return [&imp](double alpha, double beta, double) -> Mat34 {
    for (const auto* list : {&imp.calibrated, &imp.holdout})
      for (const ImportTruthView& v : *list)
        if (std::abs(v.alpha_deg - alpha) < 1e-9 && std::abs(v.beta_deg - beta) < 1e-9) return v.P;
    throw std::runtime_error("no real view at this read-out");
  };
}

std::vector<ViewKey> keys(const std::vector<ImportTruthView>& vs) {
  std::vector<ViewKey> k;
  for (const ImportTruthView& v : vs) k.push_back({v.alpha_deg, v.beta_deg, v.sid_mm});
  return k;
}

struct Fitted {
  Imported imp;
  FitResult m1, m2, dumay, per_view;
  std::vector<Vec3> lattice;  // 200 mm lattice around the isocentre, the metric's
};

// One import and four fits shared by the tests below (a few seconds).
const Fitted& fitted() {
  static const Fitted f = [] {
    Fitted r;
    ImportOptions io;
    io.stride = 8;
    io.noise_px = 0.1;
    r.imp = import_projtable(table(), io);
    r.lattice = lattice_around(r.imp.isocentre, 100.0, 5);
    auto fit = [&](ModelKind k) {
      FitOptions fo;
      fo.kind = k;
      const auto t0 = std::chrono::steady_clock::now();
      FitResult res = calibrate(r.imp.data, fo);
      std::printf("  fit %-8s %.2f s, rms %.3f px\n", model_kind_name(k),
                  std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(),
                  res.rms_px);
      return res;
    };
    r.m1 = fit(ModelKind::M1);
    r.m2 = fit(ModelKind::M2);
    r.dumay = fit(ModelKind::Dumay);
    r.per_view = fit(ModelKind::PerView);
    return r;
  }();
  return f;
}

}  // namespace

TEST(RealData, TheRunIsOnePrimarySweepAtConstantSecondary) {
  SKIP_WITHOUT_DATA();
  const ProjTable& t = table();
  ASSERT_EQ(t.version, 3);
  ASSERT_EQ(t.views.size(), 494u);
  double span = 0, smin = 1e9, smax = -1e9, step_min = 1e9, step_max = -1e9, jump = 0;
  for (std::size_t i = 0; i < t.views.size(); ++i) {
    const ProjTableView& v = t.views[i];
    EXPECT_EQ(v.number, static_cast<int>(i) + 1);
    EXPECT_LT(v.P.leftCols<3>().determinant(), 0) << "view " << i << " is not mirrored";
    smin = std::min(smin, v.secondary_deg);
    smax = std::max(smax, v.secondary_deg);
    if (i) {
      double step = v.primary_deg - t.views[i - 1].primary_deg;
      step -= 360.0 * std::round(step / 360.0);  // the file wraps at +-180
      step_min = std::min(step_min, step);
      step_max = std::max(step_max, step);
      span += step;
      jump = std::max(jump, std::abs(v.secondary_deg - t.views[i - 1].secondary_deg));
    }
  }
  std::printf("  primary %.2f -> %.2f deg, swept %.2f deg, step %.3f..%.3f; secondary %.3f..%.3f "
              "deg, largest step %.4f\n", t.views.front().primary_deg, t.views.back().primary_deg,
              span, step_min, step_max, smin, smax, jump);
  EXPECT_LT(span, -180.0) << "a rotational run sweeps more than 180 degrees (here downwards)";
  EXPECT_LT(step_max, -0.3) << "the primary angle decreases steadily";
  EXPECT_GT(step_min, -0.6);
  EXPECT_LT(smax - smin, 1.0) << "the secondary angle stays within a degree";
  EXPECT_LT(jump, 0.05) << "the secondary drifts smoothly";

  const Imported imp = import_projtable(t, ImportOptions{});
  double ratio_dev = 0, skew = 0;
  for (const auto* list : {&imp.calibrated, &imp.holdout})
    for (const ImportTruthView& v : *list) {
      EXPECT_GT(v.P.leftCols<3>().determinant(), 0);
      ratio_dev = std::max(ratio_dev, std::abs(v.dec.fx / v.dec.fy - 1));
      skew = std::max(skew, std::abs(v.dec.skew));
    }
  std::printf("  SID = f * 0.308 mm: %.1f..%.1f (median %.1f); |fx/fy - 1| <= %.2g, |skew| <= %.2g px;"
              " isocentre (%.1f, %.1f, %.1f)\n", imp.sid_min_mm, imp.sid_max_mm, imp.sid_median_mm,
              ratio_dev, skew, imp.isocentre.x(), imp.isocentre.y(), imp.isocentre.z());
  EXPECT_LT(ratio_dev, 0.01) << "pixels are square to 1 %";
  EXPECT_GT(imp.sid_min_mm, 1000.0);
  EXPECT_LT(imp.sid_max_mm, 1400.0);
}

TEST(RealData, TheImportKeepsTheLatticeOnTheDetectorAndFlipsTheImage) {
  SKIP_WITHOUT_DATA();
  ImportOptions io;
  io.stride = 8;
  const Imported imp = import_projtable(table(), io);
  ASSERT_EQ(imp.data.views.size(), 62u);
  ASSERT_EQ(imp.holdout.size(), 432u);
  std::size_t min_points = imp.data.phantom.size();
  for (std::size_t j = 0; j < imp.data.views.size(); ++j) {
    const DatasetView& v = imp.data.views[j];
    // A few lattice corners leave the 960 px height at some views.
    EXPECT_GE(v.points.size(), 0.95 * imp.data.phantom.size()) << "view " << j;
    min_points = std::min(min_points, v.points.size());
    EXPECT_EQ(v.beta_deg, imp.secondary_written_deg);
    if (j) { EXPECT_LT(v.alpha_deg, imp.data.views[j - 1].alpha_deg) << "alpha is unwrapped"; }
    // The flipped point is the mirror of the real matrix's projection.
    const ProjTableView& real = table().views[imp.calibrated[j].table_index];
    const Vec3& X = imp.data.phantom.at(v.points[0].id);
    const Eigen::Vector2d uv = (real.P.leftCols<3>() * X + real.P.col(3)).hnormalized();
    EXPECT_NEAR(v.points[0].u, imp.data.width - 1.0 - uv.x(), 1e-9);
    EXPECT_NEAR(v.points[0].v, uv.y(), 1e-9);
  }
  std::printf("  alpha %.2f -> %.2f deg, beta %.1f deg; fewest points in a view %zu of %zu\n",
              imp.data.views.front().alpha_deg, imp.data.views.back().alpha_deg,
              imp.secondary_written_deg, min_points, imp.data.phantom.size());
}

TEST(RealData, TheReaderNamesTheBadLine) {
  const std::string p = (std::filesystem::temp_directory_path() / "carm_bad_projtable.txt").string();
  {
    std::ofstream o(p);
    o << "projtable version 3\nsome date\n2\n@ 1\n10 0\n1 0 0 0\n0 1 0 0\n0 0 1 1\n@ 2\n11 x\n";
  }
  try {
    read_projtable(p);
    ADD_FAILURE() << "a bad number was accepted";
  } catch (const ProjTableError& e) {
    EXPECT_NE(std::string(e.what()).find(p + ":10:"), std::string::npos) << e.what();
  }
  std::filesystem::remove(p);
}

TEST(RealData, SecondaryNeverMovesSoRAndTheSplitAreHeld) {
  SKIP_WITHOUT_DATA();
  const Fitted& f = fitted();
  for (const FitResult* res : {&f.m1, &f.m2}) {
    bool r_held = false, split_held = false;
    for (const ParamReport& p : res->params) {
      if (p.name == "r" && p.held) r_held = true;
      if (p.held && (p.name.rfind("E0", 0) == 0 || p.name.rfind("Eac", 0) == 0)) split_held = true;
    }
    EXPECT_TRUE(r_held) << model_kind_name(res->model.kind) << ": r must be reported held";
    EXPECT_TRUE(split_held) << model_kind_name(res->model.kind)
                            << ": the E0/Eac split must be reported held";
    // One note per reason: the twenty u0/v0 terms that beta's standstill leaves
    // undetermined share one, which names the first six and counts the rest.
    int held = 0, held_notes = 0;
    for (const ParamReport& p : res->params) held += p.held && p.name.rfind("flex.", 0) != 0;
    for (const std::string& n : res->notes) {
      if (n.rfind("held ", 0) != 0 || n.find(" flex terms at 0") != std::string::npos) continue;
      ++held_notes;
      const std::size_t at = n.find(" terms) at their starting values");
      if (at == std::string::npos) continue;
      const int terms = std::stoi(n.substr(n.rfind('(', at) + 1));
      const std::string list = n.substr(5, n.rfind('(', at) - 6);
      const std::size_t more = list.find(" and ");
      const int listed = int(std::count(list.begin(), list.end(), ',')) + 1;
      EXPECT_EQ(more == std::string::npos ? listed : listed + std::stoi(list.substr(more + 5)),
                terms)
          << n;
    }
    if (res->model.kind == ModelKind::M2) {
      EXPECT_LT(held_notes, held / 4);
      bool named = false;
      for (const std::string& n : res->notes)
        named = named || (n.find("u0[2], ") != std::string::npos &&
                          n.find("(20 terms)") != std::string::npos);
      EXPECT_TRUE(named) << "the u0/v0 terms held for one reason are not one note";
    }
    for (const std::string& n : res->notes) std::printf("  %s note: %s\n", model_kind_name(res->model.kind), n.c_str());
    for (const ParamReport& p : res->params)
      if (p.held) std::printf("  %s held %s = %.4g: %s\n", model_kind_name(res->model.kind),
                              p.name.c_str(), p.value, p.why.c_str());
  }
}

TEST(RealData, ModelsReproduceTheRealMatrices) {
  SKIP_WITHOUT_DATA();
  const Fitted& f = fitted();
  const TrueCamera real = real_camera(f.imp);
  const auto at_cal = keys(f.imp.calibrated), at_held = keys(f.imp.holdout);
  const TruthSummary m1 = model_truth_error(f.m1.model, at_cal, real, f.lattice);
  const TruthSummary pv = model_truth_error(f.per_view.model, at_cal, real, f.lattice);
  const TruthSummary m2 = model_truth_error(f.m2.model, at_held, real, f.lattice);
  const TruthSummary m2c = model_truth_error(f.m2.model, at_cal, real, f.lattice);
  const TruthSummary du = model_truth_error(f.dumay.model, at_held, real, f.lattice);
  auto show = [](const char* what, const TruthSummary& s) {
    std::printf("  %-28s mean %.3f px, worst view mean %.3f, max %.3f px\n", what, s.mean_px,
                s.worst_view_mean_px, s.max_px);
  };
  show("M1 at calibrated (62)", m1);
  show("per-view at calibrated (62)", pv);
  show("M2 at calibrated (62)", m2c);
  show("M2 held out (432)", m2);
  show("Dumay held out (432)", du);
  std::printf("  M2 degrees (%d, %d); Dumay / M2 held-out mean = %.1f\n", f.m2.model.u0_poly.degree,
              f.m2.model.v0_poly.degree, du.mean_px / m2.mean_px);
  RecordProperty("m1_cal_mean_px", std::to_string(m1.mean_px));
  RecordProperty("m2_heldout_mean_px", std::to_string(m2.mean_px));
  RecordProperty("dumay_heldout_mean_px", std::to_string(du.mean_px));
  // Measured (stride 8, 0.1 px noise, seed 1; docs/realdata.md): M1 1.17 / max 6.3,
  // per-view 0.68, M2 held-out 1.26 / max 6.5, Dumay held-out 4.30 px (3.4 x M2).
  // Per-view is not at the noise floor: its square-pixel, zero-skew K cannot express the
  // real matrices' skew (up to 4.8 px) and fx/fy (up to 0.56 %).
  EXPECT_LT(pv.mean_px, 1.0);
  EXPECT_LT(m1.mean_px, 1.6);
  EXPECT_LT(m1.max_px, 10.0);
  EXPECT_GE(m1.mean_px, pv.mean_px) << "per-view is the upper bound at the calibrated views";
  EXPECT_LT(m2.mean_px, 1.7) << "M2 at the 432 views it never saw";
  EXPECT_LT(m2.max_px, 10.0);
  EXPECT_GT(du.mean_px, 2.5 * m2.mean_px) << "the non-ideal model must beat the ideal one";
}

// Flex on the real gantry (docs/realdata.md, P1): the bending the rigid chain cannot follow.
// Measured (stride 8, 0.1 px noise, seed 1): flex 0.590 px mean at the 432 held-out views
// (worst view 2.02, max 4.9) against M2's 1.255; a table of the true matrices interpolated
// linearly gives 0.544 px, their jitter 0.414 (bench_realdata_flex).
TEST(RealData, FlexHalvesTheRigidModelsErrorAtHeldOutViews) {
  SKIP_WITHOUT_DATA();
  const Fitted& f = fitted();
  FitOptions fo;
  fo.kind = ModelKind::Flex;
  const FitResult flex = calibrate(f.imp.data, fo);
  ASSERT_EQ(flex.model.kind, ModelKind::Flex) << "the 3-D lattice must let flex beat M2";
  const TruthSummary fh =
      model_truth_error(flex.model, keys(f.imp.holdout), real_camera(f.imp), f.lattice);
  const TruthSummary m2 =
      model_truth_error(f.m2.model, keys(f.imp.holdout), real_camera(f.imp), f.lattice);
  std::printf("  flex held out (432): mean %.3f px, worst view %.3f, max %.3f; M2 %.3f px\n",
              fh.mean_px, fh.worst_view_mean_px, fh.max_px, m2.mean_px);
  EXPECT_LT(fh.mean_px, 0.7);
  EXPECT_LT(fh.mean_px, 0.6 * m2.mean_px);
  EXPECT_LT(fh.max_px, 8.0);
}

// The paper's planar board over a 60 deg part: only constant aspect and skew are tried
// (docs/model.md, "Flex"); never worse than M2. Measured (-90 .. -30 deg, every 5th view,
// constant secondary): flex 0.901 px, M2 1.029 px at the 120 held-out views.
TEST(RealData, FlexWithThePlanarBoardIsNeverWorseThanM2) {
  SKIP_WITHOUT_DATA();
  ImportOptions io;
  io.stride = 5;
  io.noise_px = 0.1;
  io.phantom = "board";
  io.primary_lo_deg = -90;
  io.primary_hi_deg = -30;
  const Imported imp = import_projtable(table(), io);
  const std::vector<Vec3> lattice = lattice_around(imp.isocentre, 100.0, 5);
  auto fit = [&](ModelKind k) {
    FitOptions fo;
    fo.kind = k;
    return model_truth_error(calibrate(imp.data, fo).model, keys(imp.holdout), real_camera(imp),
                             lattice);
  };
  const TruthSummary flex = fit(ModelKind::Flex), m2 = fit(ModelKind::M2);
  std::printf("  board, -90 .. -30 deg: flex %.3f px, M2 %.3f px at %zu held-out views\n",
              flex.mean_px, m2.mean_px, imp.holdout.size());
  EXPECT_LE(flex.mean_px, m2.mean_px);
}

// The file's own secondary (it drifts over 0.9 deg): no two views of one primary are a
// degree apart in beta, so r cannot be estimated and must be reported held (left free, it
// went to -621 mm); the model must still reproduce the held-out views.
TEST(RealData, WithTheFilesDriftingSecondaryM2StillReproducesTheViews) {
  SKIP_WITHOUT_DATA();
  ImportOptions io;
  io.stride = 8;
  io.noise_px = 0.1;
  io.secondary = "file";
  const Imported imp = import_projtable(table(), io);
  FitOptions fo;
  fo.kind = ModelKind::M2;
  const FitResult res = calibrate(imp.data, fo);
  const std::vector<Vec3> lattice = lattice_around(imp.isocentre, 100.0, 5);
  const TruthSummary m2 = model_truth_error(res.model, keys(imp.holdout), real_camera(imp), lattice);
  bool r_held = false;
  for (const ParamReport& p : res.params)
    if (p.name == "r") {
      std::printf("  r = %.1f mm (sigma %.3g), %s\n", p.value, p.sigma, p.held ? "held" : "fitted");
      r_held = p.held && p.value > 0;
    }
  EXPECT_TRUE(r_held) << "r must be held (at a positive value) when beta barely changes";
  std::printf("  M2 held out (432), file secondary: mean %.3f px, worst view mean %.3f, max %.3f px; "
              "degrees (%d, %d)\n", m2.mean_px, m2.worst_view_mean_px, m2.max_px,
              res.model.u0_poly.degree, res.model.v0_poly.degree);
  // Measured with r free: mean 0.92, max 6.2 px, degrees (2, 4), r = -621 mm. With r held:
  // see the printed line (bench/RESULTS.md).
  EXPECT_LT(m2.mean_px, 1.3);
  EXPECT_LT(m2.max_px, 10.0);
}

// The command line writes a dataset and a truth file that the fitter's readers accept.
TEST(RealData, TheCommandLineWritesADatasetAndATruthFile) {
  SKIP_WITHOUT_DATA();
  const auto dir = std::filesystem::temp_directory_path() / "carm_realdata_cli";
  std::filesystem::remove_all(dir);
  const std::string cmd = std::string(CARM_IMPORT_EXE) + " " + table_path() + " --out " +
                          dir.string() + " --stride 16 --offset 3 --noise 0.2 > /dev/null";
  ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
  const Dataset d = read_dataset((dir / "dataset.json").string());
  const Truth t = read_truth_json((dir / "truth.json").string());
  ASSERT_EQ(d.views.size(), 31u);  // 494 views, indices 3, 19, ..., 483
  ASSERT_EQ(t.views.size(), d.views.size());
  EXPECT_EQ(t.holdout.size(), 494u - 31u);
  EXPECT_DOUBLE_EQ(d.pixel_spacing_mm, 0.308);
  EXPECT_EQ(d.views[0].sid_mm, 1200.0);
  for (std::size_t j = 0; j < d.views.size(); ++j) {
    EXPECT_EQ(d.views[j].alpha_deg, t.views[j].alpha_deg);
    EXPECT_EQ(d.views[j].beta_deg, t.views[j].beta_deg);
  }
  // The truth is the flipped real matrix of table view 4 (index 3), scaled to P(2, 3) = 1.
  const Mat34 expect = flip_u(table().views[3].P, 1240) / table().views[3].P(2, 3);
  EXPECT_LT((t.views[0].P - expect).cwiseAbs().maxCoeff(), 1e-9 * expect.cwiseAbs().maxCoeff());
  const std::string bad = std::string(CARM_IMPORT_EXE) + " " + table_path() + " --out " +
                          dir.string() + " --phantom sphere 2> /dev/null";
  EXPECT_NE(std::system(bad.c_str()), 0) << "an unknown phantom must be refused";
  std::filesystem::remove_all(dir);
}
