// A declared read-out (image.readout, docs/dataset-format.md) against the simulator's
// truth. A planar board imaged through a detector read out mirrored in u: its points are
// the simulator's, flipped (u' = W - 1 - u), and the true camera of that image is F P_true,
// with F the flip. Declared, the fit must give that camera at held-out orientations and for
// 3-D points off the board's plane. Undeclared, the same points fit as well (a mirrored
// board is the board seen from its other side), the camera is right on the board's plane and
// wrong off it: the failure the declaration exists for, measured and printed here.
#include "calib/calibrate.hpp"
#include "init/input_checks.hpp"
#include "sim/sim.hpp"
#include "truth/truth.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

namespace carm::fit {
namespace {

Dataset mirrored_copy(const Dataset& d, Readout r) {
  Dataset m = d;
  for (DatasetView& v : m.views)
    for (ImagePoint& p : v.points) {
      const Eigen::Vector2d uv = flip_pixel(r, d.width, d.height, {p.u, p.v});
      p.u = uv.x();
      p.v = uv.y();
    }
  return m;
}

std::vector<ViewKey> keys(const std::vector<Orientation>& o, double sid) {
  std::vector<ViewKey> k;
  for (const Orientation& v : o) k.push_back({v.alpha_deg, v.beta_deg, sid});
  return k;
}

struct Lattices {
  std::vector<Vec3> on_plane, off_plane;  // |Z| < 1e-9 and |Z| >= 50 mm
};

Lattices lattices_around_isocentre(const SimCarm& c, const std::vector<Orientation>& at,
                                   double sid) {
  std::vector<Ray> rays;
  for (const Orientation& o : at) rays.push_back(central_ray(c.P(o.alpha_deg, o.beta_deg, sid)));
  Vec3 centre = rays_centre(rays);
  centre.z() = 0.0;  // the board's plane through the lattice's middle layer
  Lattices l;
  for (const Vec3& x : lattice_around(centre, 100.0, 5)) {
    if (std::fabs(x.z()) < 1e-9) l.on_plane.push_back(x);
    if (std::fabs(x.z()) >= 50.0) l.off_plane.push_back(x);
  }
  return l;
}

struct Errors {
  double on_plane_px = 0, off_plane_px = 0;  // mean over the held-out views
};

Errors heldout_error(const Model& m, const SimCarm& c, Readout truth_readout, const Lattices& l) {
  const Mat3 F = readout_flip(truth_readout, c.width, c.height);
  const auto P_true = [&](double a, double b, double s) -> Mat34 { return F * c.P(a, b, s); };
  const auto hold = keys(paper_holdout_grid(), 1000.0);
  return {model_truth_error(m, hold, P_true, l.on_plane).mean_px,
          model_truth_error(m, hold, P_true, l.off_plane).mean_px};
}

class MirroredBoard : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    carm_ = new SimCarm(default_carm());
    SimOptions so;
    so.noise_px = 0.1;
    proper_ = new Dataset(simulate(*carm_, so));
    lattices_ = new Lattices(lattices_around_isocentre(*carm_, so.orientations, 1000.0));
  }
  static void TearDownTestSuite() {
    delete carm_;
    delete proper_;
    delete lattices_;
  }
  static FitResult fit(const Dataset& d) {
    FitOptions fo;
    fo.kind = ModelKind::M2;
    fo.flex_auto = false;
    return calibrate(d, fo);
  }
  static SimCarm* carm_;
  static Dataset* proper_;
  static Lattices* lattices_;
};
SimCarm* MirroredBoard::carm_ = nullptr;
Dataset* MirroredBoard::proper_ = nullptr;
Lattices* MirroredBoard::lattices_ = nullptr;

// The baseline of the same run: the proper read-out, fitted as it is.
TEST_F(MirroredBoard, ProperReadoutBaseline) {
  const FitResult r = fit(*proper_);
  EXPECT_EQ(r.model.flags & (kModelMirroredU | kModelMirroredV), 0u);
  const Errors e = heldout_error(r.model, *carm_, Readout::Proper, *lattices_);
  EXPECT_LE(e.on_plane_px, 0.3);
  EXPECT_LE(e.off_plane_px, 0.3);
  std::printf("proper read-out: held-out truth error on the board's plane %.3f px, off it %.3f px\n",
              e.on_plane_px, e.off_plane_px);
}

TEST_F(MirroredBoard, DeclaredReadoutMatchesTruthOffThePlane) {
  for (Readout ro : {Readout::MirroredU, Readout::MirroredV}) {
    Dataset d = mirrored_copy(*proper_, ro);
    d.readout = ro;
    const FitResult r = fit(d);
    EXPECT_EQ(readout_of_flags(r.model.flags), ro);
    const Errors e = heldout_error(r.model, *carm_, ro, *lattices_);
    EXPECT_LE(e.on_plane_px, 0.3) << readout_name(ro);
    EXPECT_LE(e.off_plane_px, 0.3) << readout_name(ro);
    // the model's K is the mirrored camera's: fx (fy) negative
    Pose p;
    ASSERT_EQ(reference_eval(r.model, 10.0, 5.0, 1000.0, &p), EvalStatus::Ok);
    EXPECT_LT(ro == Readout::MirroredU ? p.K(0, 0) : p.K(1, 1), 0.0);
    EXPECT_GT(p.R.determinant(), 0.0);
    std::printf("%s declared: held-out truth error on the board's plane %.3f px, off it %.3f px\n",
                readout_name(ro), e.on_plane_px, e.off_plane_px);
  }
}

TEST_F(MirroredBoard, UndeclaredIsRightOnThePlaneAndWrongOffIt) {
  const Dataset d = mirrored_copy(*proper_, Readout::MirroredU);  // readout left proper
  const FitResult r = fit(d);
  EXPECT_EQ(r.model.flags & (kModelMirroredU | kModelMirroredV), 0u);
  const Errors e = heldout_error(r.model, *carm_, Readout::MirroredU, *lattices_);
  EXPECT_LE(e.on_plane_px, 0.3);   // the board's plane is imaged right
  EXPECT_GE(e.off_plane_px, 10.0);  // the reflected world: points 50-100 mm off it are not
  std::printf("mirrored-u undeclared: held-out truth error on the board's plane %.3f px, off it "
              "%.1f px (the reflected world)\n",
              e.on_plane_px, e.off_plane_px);
}

// A 3-D phantom judges the declaration, on the points after the declared flip.
Dataset volume_dataset(const SimCarm& carm) {
  SimOptions so;
  so.noise_px = 0.1;
  so.phantom = lattice_phantom(Vec3(0, 0, 0), 5, 25.0);
  so.phantom_name = "lattice-5x5x5";
  Dataset d = simulate(carm, so);
  d.pixel_spacing_mm = carm.pixel_pitch_mm;
  return d;
}

FitOptions m2_options() {
  FitOptions fo;
  fo.kind = ModelKind::M2;
  fo.flex_auto = false;
  return fo;
}

std::string refusal(const Dataset& d) {
  try {
    calibrate(d, m2_options());
  } catch (const std::exception& e) {
    return e.what();
  }
  return "accepted";
}

TEST(DeclaredReadout3d, ContradictedDeclarationIsRefused) {
  Dataset d = volume_dataset(default_carm());
  d.readout = Readout::MirroredU;  // the images are proper
  const std::string msg = refusal(d);
  EXPECT_NE(msg.find("image.readout = \"mirrored-u\""), std::string::npos) << msg;
  EXPECT_NE(msg.find("contradicted by the 3-D phantom"), std::string::npos) << msg;
}

TEST(DeclaredReadout3d, MirroredImagesAreRefusedUndeclaredAndFitDeclared) {
  const SimCarm carm = default_carm();
  Dataset d = mirrored_copy(volume_dataset(carm), Readout::MirroredV);
  const std::string msg = refusal(d);  // undeclared: the existing judge
  EXPECT_NE(msg.find("the image read-out is mirrored"), std::string::npos) << msg;
  d.readout = Readout::MirroredV;
  const FitResult r = calibrate(d, m2_options());
  EXPECT_EQ(readout_of_flags(r.model.flags), Readout::MirroredV);
  std::vector<Ray> rays;
  for (const Orientation& o : paper_grid()) rays.push_back(central_ray(carm.P(o.alpha_deg, o.beta_deg, 1000)));
  const Mat3 F = readout_flip(Readout::MirroredV, carm.width, carm.height);
  const TruthSummary e = model_truth_error(
      r.model, keys(paper_holdout_grid(), 1000.0),
      [&](double a, double b, double s) -> Mat34 { return F * carm.P(a, b, s); },
      lattice_around(rays_centre(rays), 100.0, 5));
  EXPECT_LE(e.mean_px, 0.3);
  std::printf("3-D phantom, mirrored-v declared: held-out truth error %.3f px\n", e.mean_px);
}

}  // namespace
}  // namespace carm::fit
