// The importer's protocols of the real-gantry benchmark (docs/realdata.md, "Every method on
// the same data"): a part of the sweep (--primary-range), the secondary rounded per view
// (--secondary round), the board in its own frame facing the part, and their errors; each
// against the whole-run import or the file's own numbers.
#include <gtest/gtest.h>

#include <Eigen/LU>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <set>

#include "dataset/dataset.hpp"
#include "import_projtable/projtable.hpp"
#include "shared_table.hpp"
#include "truth/truth.hpp"

using namespace carm::fit;

namespace {

// Every view of the run, in table order, as the whole-run import writes it.
std::vector<ImportTruthView> whole_run() {
  ImportOptions io;
  io.stride = 1;
  return import_projtable(table(), io).calibrated;
}

}  // namespace

TEST(ImportProtocols, APrimaryRangeKeepsThePartsViewsAndStridesWithinIt) {
  SKIP_WITHOUT_DATA();
  const std::vector<ImportTruthView> all = whole_run();
  ASSERT_EQ(all.size(), 494u);
  std::vector<const ImportTruthView*> in_part;
  for (const ImportTruthView& v : all)
    if (v.alpha_deg >= -30 && v.alpha_deg <= 30) in_part.push_back(&v);
  ImportOptions io;
  io.primary_lo_deg = -30;
  io.primary_hi_deg = 30;
  io.stride = 5;
  io.offset = 2;
  const Imported part = import_projtable(table(), io);
  std::printf("  part -30..30 deg: %zu of 494 views, %zu calibrated\n", in_part.size(),
              part.calibrated.size());
  ASSERT_GT(in_part.size(), 140u) << "60 deg of a 0.4 deg-step sweep";
  ASSERT_EQ(part.calibrated.size() + part.holdout.size(), in_part.size());
  ASSERT_EQ(part.data.views.size(), part.calibrated.size());
  std::size_t c = 0, h = 0;
  for (std::size_t k = 0; k < in_part.size(); ++k) {
    const bool calibrated = k % 5 == 2;  // every 5th view of the part, from its third
    const ImportTruthView& got = calibrated ? part.calibrated.at(c++) : part.holdout.at(h++);
    EXPECT_EQ(got.table_index, in_part[k]->table_index) << "view " << k << " of the part";
    // The part's read-outs and matrices are the whole run's (one centring for every part).
    EXPECT_EQ(got.alpha_deg, in_part[k]->alpha_deg);
    EXPECT_EQ(got.beta_deg, in_part[k]->beta_deg);
    EXPECT_EQ(got.P, in_part[k]->P);
  }
  EXPECT_EQ(part.data.views[0].alpha_deg, part.calibrated[0].alpha_deg);
}

TEST(ImportProtocols, ABadOrEmptyRangeIsRefusedByName) {
  SKIP_WITHOUT_DATA();
  ImportOptions io;
  io.primary_lo_deg = 30;
  io.primary_hi_deg = -30;
  try {
    import_projtable(table(), io);
    ADD_FAILURE() << "LO > HI was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("--primary-range"), std::string::npos) << e.what();
  }
  io.primary_lo_deg = 120;
  io.primary_hi_deg = 180;
  try {
    import_projtable(table(), io);
    ADD_FAILURE() << "a range beyond the run was accepted";
  } catch (const ProjTableError& e) {
    EXPECT_NE(std::string(e.what()).find("selects no view"), std::string::npos) << e.what();
  }
  io.primary_lo_deg = -30;
  io.primary_hi_deg = 30;
  io.secondary = "rounded";
  EXPECT_THROW(import_projtable(table(), io), std::invalid_argument);
}

TEST(ImportProtocols, TheRoundedSecondaryIsTheFilesValueToOneDecimal) {
  SKIP_WITHOUT_DATA();
  ImportOptions io;
  io.stride = 1;
  io.secondary = "round";
  const Imported imp = import_projtable(table(), io);
  std::set<long> tenths;
  for (const ImportTruthView& v : imp.calibrated) {
    const double file = table().views[v.table_index].secondary_deg;
    EXPECT_LE(std::abs(v.beta_deg - file), 0.05 + 1e-12) << "view " << v.table_index;
    EXPECT_NEAR(10 * v.beta_deg, std::round(10 * v.beta_deg), 1e-9) << "a multiple of 0.1 deg";
    tenths.insert(std::lround(10 * v.beta_deg));
  }
  // The file drifts from -0.06 to 0.87 deg: rounded, -0.1 .. 0.9 in steps of 0.1.
  EXPECT_EQ(*tenths.begin(), -1);
  EXPECT_EQ(*tenths.rbegin(), 9);
  EXPECT_EQ(tenths.size(), 11u);
}

TEST(ImportProtocols, TheBoardLiesInItsOwnZ0AndFacesThePart) {
  SKIP_WITHOUT_DATA();
  ImportOptions io;
  io.phantom = "board";
  io.primary_lo_deg = -90;
  io.primary_hi_deg = -30;
  io.stride = 5;
  const Imported imp = import_projtable(table(), io);
  for (const auto& [id, X] : imp.data.phantom) ASSERT_EQ(X.z(), 0.0) << "point " << id;
  EXPECT_EQ(imp.isocentre, Vec3::Zero()) << "the board is centred at the isocentre";
  const Mat3 R = imp.world_from_board.topLeftCorner<3, 3>();
  EXPECT_LT((R.transpose() * R - Mat3::Identity()).norm(), 1e-12);
  EXPECT_NEAR(R.determinant(), 1.0, 1e-12);
  double most_tilted = 0, least_tilted = 90;
  for (const auto* list : {&imp.calibrated, &imp.holdout})
    for (const ImportTruthView& v : *list) {
      // The truth in the board's frame is the file's flipped matrix after the board pose.
      const Mat34 file = flip_u(table().views[v.table_index].P, io.width) * imp.world_from_board;
      const Mat34 want = file / file(2, 3);
      EXPECT_LT((v.P - want).cwiseAbs().maxCoeff(), 1e-9 * want.cwiseAbs().maxCoeff());
      // Angle between the beam and the board's normal.
      const double tilt = std::acos(std::abs(v.dec.R(2, 2))) / kDegToRad;
      most_tilted = std::max(most_tilted, tilt);
      least_tilted = std::min(least_tilted, tilt);
    }
  std::printf("  board tilt to the beam over -90..-30 deg: %.1f .. %.1f deg; %zu points in view 0\n",
              least_tilted, most_tilted, imp.data.views[0].points.size());
  EXPECT_LT(least_tilted, 0.5) << "face-on at the part's middle";
  EXPECT_LT(most_tilted, 31.0) << "never more than half the part away from face-on";
  for (const DatasetView& v : imp.data.views) EXPECT_GE(v.points.size(), 400u);
}

TEST(ImportProtocols, TheCommandLineTakesTheNewOptionsAndRefusesBadOnes) {
  SKIP_WITHOUT_DATA();
  const auto dir = std::filesystem::temp_directory_path() / "carm_realdata_protocols";
  std::filesystem::remove_all(dir);
  const std::string base = std::string(CARM_IMPORT_EXE) + " " + table_path() + " --out " + dir.string();
  const std::string ok = base + " --primary-range -30 30 --stride 5 --secondary round --phantom board > /dev/null";
  ASSERT_EQ(std::system(ok.c_str()), 0) << ok;
  const Dataset d = read_dataset((dir / "dataset.json").string());
  const Truth t = read_truth_json((dir / "truth.json").string());
  EXPECT_EQ(d.views.size(), 30u);
  EXPECT_EQ(t.views.size() + t.holdout.size(), 149u);
  for (const DatasetView& v : d.views) {
    EXPECT_GE(v.alpha_deg, -30.0);
    EXPECT_LE(v.alpha_deg, 30.0);
  }
  std::filesystem::remove_all(dir);
  auto status = [&](const std::string& args) {
    const std::string cmd = base + " " + args + " > /dev/null 2>&1";
    const int s = std::system(cmd.c_str());
    return WIFEXITED(s) ? WEXITSTATUS(s) : -1;
  };
  EXPECT_EQ(status("--primary-range 30 -30"), 2) << "LO above HI is a usage error";
  EXPECT_EQ(status("--primary-range 30"), 2) << "the range needs two numbers";
  EXPECT_EQ(status("--secondary rounded"), 2);
  EXPECT_EQ(status("--board-facing east --phantom board"), 2);
  EXPECT_EQ(status("--primary-range 120 180"), 1) << "a range beyond the run is bad input";
  EXPECT_FALSE(std::filesystem::exists(dir / "dataset.json")) << "nothing written on failure";
}
