#include "import_projtable/projtable.hpp"

#include "dataset/physical_ranges.hpp"

#include "sim/sim.hpp"
#include "truth/truth.hpp"
#include "truth/truth_write.hpp"
#include "util/json_write.hpp"
#include "util/decimals.hpp"  // exact_text

#include <cjson/cJSON.h>

#include <Eigen/Cholesky>
#include <Eigen/LU>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>

namespace carm::fit {

namespace {

[[noreturn]] void fail(const std::string& path, int line, const std::string& what) {
  throw ProjTableError(path + ":" + std::to_string(line) + ": " + what +
                       " (expected CONRAD's \"projtable version 3\" layout: header, count, then "
                       "\"@ n\", \"primary secondary\" and 3 rows of 4 numbers per view)");
}

bool blank_or_comment(const std::string& s) {
  const auto p = s.find_first_not_of(" \t\r");
  return p == std::string::npos || s[p] == '#';
}

std::vector<double> numbers(const std::string& s, const std::string& path, int line, int want) {
  std::istringstream in(s);
  std::vector<double> v;
  std::string tok;
  while (in >> tok) {
    try {
      std::size_t used = 0;
      v.push_back(std::stod(tok, &used));
      if (used != tok.size()) throw std::invalid_argument(tok);
    } catch (const std::exception&) {
      fail(path, line, "\"" + tok + "\" is not a number");
    }
    if (!std::isfinite(v.back())) fail(path, line, "a number is not finite");
  }
  if (static_cast<int>(v.size()) != want)
    fail(path, line, "expected " + std::to_string(want) + " numbers, found " +
                         std::to_string(v.size()));
  return v;
}


std::string short_num(double v) {  // for messages
  std::ostringstream s;
  s << v;
  return s.str();
}

// tv->P = P scaled to P(2, 3) = 1 with points in front at w > 0, and its decomposition.
void set_proper_camera(const Mat34& P, ImportTruthView* tv) {
  tv->dec = decompose(P);
  tv->P = P / P(2, 3);
  if (tv->P.row(2).head<3>().dot(tv->dec.R.row(2).transpose()) < 0) tv->P = -tv->P;
}

// The board's pose (board -> world): centred at the isocentre, parallel to the detector of
// the view nearest to the facing angle (its x, y along that image's axes, z along the
// beam). A rotational run turns about one axis, and in CONRAD's world the board's default
// place (Z = 0) contains that axis and every beam: it would be seen edge-on in every view.
Mat4 board_pose(const std::vector<ImportTruthView>& all, const Imported& imp,
                const ImportOptions& opt) {
  double facing = opt.board_facing_deg;
  if (std::isnan(facing)) {  // the middle of the selected part
    double lo = 1e300, hi = -1e300;
    for (const ImportTruthView& tv : all)
      if (tv.alpha_deg >= opt.primary_lo_deg && tv.alpha_deg <= opt.primary_hi_deg) {
        lo = std::min(lo, tv.alpha_deg);
        hi = std::max(hi, tv.alpha_deg);
      }
    facing = 0.5 * (lo + hi);
  }
  const ImportTruthView* nearest = &all.front();
  for (const ImportTruthView& tv : all)
    if (std::abs(tv.alpha_deg - facing) < std::abs(nearest->alpha_deg - facing)) nearest = &tv;
  return rigid(nearest->dec.R.transpose(), imp.isocentre);  // R's columns: the camera's axes
}

}  // namespace

ProjTable read_projtable(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw ProjTableError(path + ": cannot open the projTable (check the path)");
  ProjTable t;
  t.path = path;
  std::vector<std::string> lines;
  for (std::string s; std::getline(in, s);) lines.push_back(s);
  int i = 0;
  const int n = static_cast<int>(lines.size());
  auto next = [&]() {  // index of the next meaningful line
    while (i < n && blank_or_comment(lines[i])) ++i;
    if (i >= n) fail(path, n, "unexpected end of file");
    return i++;
  };
  {
    const int l = next();
    std::istringstream h(lines[l]);
    std::string w1, w2;
    h >> w1 >> w2 >> t.version;
    if (w1 != "projtable" || w2 != "version" || !h) fail(path, l + 1, "not a projtable header");
    if (t.version != 3) fail(path, l + 1, "projtable version " + std::to_string(t.version) +
                                              " is not supported (only 3)");
  }
  t.date = lines[next()];
  int count = 0;
  {
    const int l = next();
    count = static_cast<int>(numbers(lines[l], path, l + 1, 1)[0]);
    if (count <= 0) fail(path, l + 1, "the view count must be positive");
  }
  for (int k = 0; k < count; ++k) {
    ProjTableView v;
    int l = next();
    std::istringstream at(lines[l]);
    std::string mark;
    at >> mark >> v.number;
    if (mark != "@" || !at) fail(path, l + 1, "expected \"@ " + std::to_string(k + 1) + "\"");
    l = next();
    const auto ang = numbers(lines[l], path, l + 1, 2);
    v.primary_deg = ang[0];
    v.secondary_deg = ang[1];
    // A table's primary angle may start anywhere in a turn (it is unwrapped and centred
    // below), but not beyond one; the secondary is a console's CRA/CAU angle.
    if (!(std::abs(v.primary_deg) <= 360))
      fail(path, l + 1, "primary angle " + exact_text(v.primary_deg) +
                            " deg is outside [-360, 360]; give degrees within one turn");
    if (!(std::abs(v.secondary_deg) <= kBetaMaxAbsDeg))
      fail(path, l + 1, "secondary angle " + exact_text(v.secondary_deg) +
                            " deg is outside the C-arm's range [-" +
                            exact_text(kBetaMaxAbsDeg) + ", " + exact_text(kBetaMaxAbsDeg) + "]");
    for (int r = 0; r < 3; ++r) {
      l = next();
      const auto row = numbers(lines[l], path, l + 1, 4);
      for (int c = 0; c < 4; ++c) v.P(r, c) = row[c];
    }
    t.views.push_back(v);
  }
  while (i < n && blank_or_comment(lines[i])) ++i;
  if (i < n) fail(path, i + 1, "more views than the count " + std::to_string(count));
  return t;
}

Mat34 flip_u(const Mat34& P, int width) {
  Mat3 F = Mat3::Identity();
  F(0, 0) = -1;
  F(0, 2) = width - 1.0;
  return F * P;
}

Decomposed decompose(const Mat34& P_in) {
  Mat34 P = P_in;
  const Mat3 M0 = P.leftCols<3>();
  const double det = M0.determinant();
  if (!(std::abs(det) > 0)) throw ProjTableError("decompose: the matrix is singular");
  // Scale so that the depth row is a unit vector pointing into the scene; then a proper
  // camera has det > 0.
  const double s = M0.row(2).norm();
  P /= s;
  if (det < 0) throw ProjTableError("decompose: mirrored matrix (det < 0); flip it with flip_u");
  const Mat3 M = P.leftCols<3>();
  // RQ through a reversed Cholesky of M M^T = K K^T.
  Mat3 J = Mat3::Zero();
  J(0, 2) = J(1, 1) = J(2, 0) = 1;
  const Mat3 L = (J * (M * M.transpose()) * J).llt().matrixL();
  Decomposed d;
  d.K = J * L * J;
  d.R = d.K.inverse() * M;
  d.t = d.K.inverse() * P.col(3);
  d.K /= d.K(2, 2);
  d.fx = d.K(0, 0);
  d.fy = d.K(1, 1);
  d.skew = d.K(0, 1);
  d.u0 = d.K(0, 2);
  d.v0 = d.K(1, 2);
  d.source_w = -d.R.transpose() * d.t;
  return d;
}

void ImportOptions::validate() const {
  auto bad = [](const std::string& m) { throw std::invalid_argument(m); };
  if (phantom != "lattice" && phantom != "board")
    bad("--phantom must be \"lattice\" or \"board\", not \"" + phantom + "\"");
  if (lattice_n < 2 || lattice_n > 30) bad("--lattice-n must be 2..30");
  if (!(lattice_pitch_mm > 0)) bad("--lattice-pitch must be > 0 mm");
  if (!(pixel_spacing_mm > 0)) bad("--pixel-spacing must be > 0 mm");
  if (width <= 0 || height <= 0) bad("--width and --height must be positive");
  if (!(sid_mm >= 0) || !std::isfinite(sid_mm)) bad("--sid must be >= 0 (0: derived)");
  if (stride < 1) bad("--stride must be >= 1");
  if (offset < 0 || offset >= stride) bad("--offset must be in 0..stride-1");
  if (secondary != "constant" && secondary != "file" && secondary != "round")
    bad("--secondary must be \"constant\", \"file\" or \"round\", not \"" + secondary + "\"");
  if (!std::isnan(board_facing_deg) && !(std::abs(board_facing_deg) <= 360))
    bad("--board-facing must be a primary angle in [-360, 360] deg");
  if (!(primary_lo_deg < primary_hi_deg) || !std::isfinite(primary_lo_deg) ||
      !std::isfinite(primary_hi_deg))
    bad("--primary-range: LO (" + short_num(primary_lo_deg) + ") must be below HI (" +
        short_num(primary_hi_deg) + "), both finite degrees");
  if (!(noise_px >= 0) || !std::isfinite(noise_px)) bad("--noise must be >= 0 px");
}

Imported import_projtable(const ProjTable& table, const ImportOptions& opt) {
  opt.validate();
  if (table.views.empty()) throw ProjTableError(table.path + ": no views");
  Imported imp;
  imp.options = opt;
  // Unwrap the primary angle, then centre the sweep (ImportOptions::secondary's comment).
  std::vector<double> primary(table.views.size());
  double secondary_sum = 0;
  for (std::size_t i = 0; i < table.views.size(); ++i) {
    primary[i] = table.views[i].primary_deg;
    if (i) primary[i] += 360.0 * std::round((primary[i - 1] - primary[i]) / 360.0);
    secondary_sum += table.views[i].secondary_deg;
  }
  // A table's primary-angle zero is not the console's LAO/RAO zero (CONRAD's Artis sweep
  // runs 223 -> 28 deg), so the sweep is centred on 0: a 195-degree sweep then lies inside
  // the C-arm's physical range, and the constant offset goes into the chain's E0.
  const auto [lo, hi] = std::minmax_element(primary.begin(), primary.end());
  const double shift = -0.5 * (*lo + *hi);
  imp.secondary_written_deg = std::round(10.0 * secondary_sum / table.views.size()) / 10.0;
  std::vector<ImportTruthView> all;
  std::vector<double> sids;
  std::vector<Ray> rays;
  for (std::size_t i = 0; i < table.views.size(); ++i) {
    ImportTruthView tv;
    tv.table_index = static_cast<int>(i);
    tv.alpha_deg = primary[i] + shift;
    const double file_beta = table.views[i].secondary_deg;
    tv.beta_deg = opt.secondary == "file"    ? file_beta
                  : opt.secondary == "round" ? std::round(10.0 * file_beta) / 10.0
                                             : imp.secondary_written_deg;
    try {
      set_proper_camera(flip_u(table.views[i].P, opt.width), &tv);
    } catch (const ProjTableError& e) {
      throw ProjTableError(table.path + ": view @" + std::to_string(table.views[i].number) +
                           ": " + e.what());
    }
    sids.push_back(0.5 * (tv.dec.fx + tv.dec.fy) * opt.pixel_spacing_mm);
    rays.push_back(central_ray(tv.P));
    all.push_back(tv);
  }
  std::vector<double> sorted = sids;
  std::sort(sorted.begin(), sorted.end());
  imp.sid_median_mm = sorted[sorted.size() / 2];
  imp.sid_min_mm = sorted.front();
  imp.sid_max_mm = sorted.back();
  const double sid = opt.sid_mm > 0 ? opt.sid_mm : std::round(imp.sid_median_mm);
  imp.isocentre = rays_centre(rays);
  if (opt.phantom == "board") {
    // The board's frame becomes the world (as the phantom defines the world in a real
    // calibration), so it lies in Z = 0 as the fitter's closed-form start wants.
    imp.world_from_board = board_pose(all, imp, opt);
    for (ImportTruthView& tv : all) set_proper_camera(tv.P * imp.world_from_board, &tv);
    imp.isocentre = Vec3::Zero();
  }

  Dataset& d = imp.data;
  d.width = opt.width;
  d.height = opt.height;
  d.pixel_spacing_mm = opt.pixel_spacing_mm;
  d.device = "CONRAD projTable (Siemens Artis-class C-arm), " + table.date;
  if (opt.phantom == "lattice") {
    // The 3-D lattice (tools/sim) over the paper's board: a rotational run of ~200 degrees
    // sees any plane edge-on somewhere.
    d.phantom = lattice_phantom(imp.isocentre, opt.lattice_n, opt.lattice_pitch_mm);
    std::ostringstream name;
    name << "lattice-" << opt.lattice_n << "^3-" << opt.lattice_pitch_mm << "mm";
    d.phantom_name = name.str();
  } else {
    d.phantom = paper_board();
    d.phantom_name = "paper-board-27x27-10mm";
  }
  SimRng rng(opt.seed);
  int in_part = 0;  // index of the view within the selected part
  for (ImportTruthView& tv : all) {
    tv.sid_mm = sid;
    if (tv.alpha_deg < opt.primary_lo_deg || tv.alpha_deg > opt.primary_hi_deg) continue;
    if (in_part++ % opt.stride != opt.offset) {
      imp.holdout.push_back(tv);
      continue;
    }
    DatasetView v;
    v.alpha_deg = tv.alpha_deg;
    v.beta_deg = tv.beta_deg;
    v.sid_mm = sid;
    for (const auto& [id, X] : d.phantom) {
      Eigen::Vector2d uv;
      if (!project(tv.P, X, &uv)) continue;
      if (opt.noise_px > 0) {
        double z0, z1;
        rng.normal_pair(&z0, &z1);
        uv += opt.noise_px * Eigen::Vector2d(z0, z1);
      }
      if (uv.x() < -0.5 || uv.y() < -0.5 || uv.x() > opt.width - 0.5 ||
          uv.y() > opt.height - 0.5)
        continue;  // off the detector
      v.points.push_back({id, uv.x(), uv.y()});
    }
    d.views.push_back(v);
    imp.calibrated.push_back(tv);
  }
  if (in_part == 0) {
    const auto [a_lo, a_hi] = std::minmax_element(
        all.begin(), all.end(),
        [](const ImportTruthView& a, const ImportTruthView& b) { return a.alpha_deg < b.alpha_deg; });
    throw ProjTableError(table.path + ": --primary-range " + short_num(opt.primary_lo_deg) + " " +
                         short_num(opt.primary_hi_deg) + " selects no view (the written primary runs " +
                         short_num(a_lo->alpha_deg) + " .. " + short_num(a_hi->alpha_deg) + " deg)");
  }
  if (d.views.empty())
    throw ProjTableError(table.path + ": --offset " + std::to_string(opt.offset) +
                         " leaves no view to calibrate in the " + std::to_string(in_part) +
                         " selected views");
  return imp;
}

std::string imported_truth_json(const Imported& imp, const ProjTable& table) {
  auto file_views = [&table](const std::vector<ImportTruthView>& vs) {
    std::vector<TruthFileView> out;
    for (const ImportTruthView& v : vs) {
      TruthFileView fv;
      fv.view.alpha_deg = v.alpha_deg;
      fv.view.beta_deg = v.beta_deg;
      fv.view.sid_mm = v.sid_mm;
      fv.view.P = v.P;
      fv.view.f_px = 0.5 * (v.dec.fx + v.dec.fy);
      fv.view.u0_px = v.dec.u0;
      fv.view.v0_px = v.dec.v0;
      const int number = table.views[v.table_index].number;
      fv.members = [number](cJSON* o) { json::add_exact(o, "table_view", number); };
      out.push_back(std::move(fv));
    }
    return out;
  };
  TruthFile file;  // the format is fitter/truth's (truth_write.hpp)
  file.format = "carm-projtable-truth";
  file.head = [&imp, &table](cJSON* r) {
    cJSON_AddStringToObject(r, "source", ("CONRAD projTable " + table.path).c_str());
    cJSON_AddStringToObject(r, "note", "P flipped left-right (u' = W - 1 - u), as the dataset");
    const ImportOptions& o = imp.options;
    cJSON* in = cJSON_AddObjectToObject(r, "import");
    cJSON_AddStringToObject(in, "phantom", o.phantom.c_str());
    json::add_exact(in, "stride", o.stride);
    json::add_exact(in, "offset", o.offset);
    json::add_exact(in, "noise_px", o.noise_px);
    json::add_uint64(in, "seed", o.seed);
    cJSON_AddStringToObject(in, "secondary", o.secondary.c_str());
    const double range[2] = {o.primary_lo_deg, o.primary_hi_deg};
    cJSON_AddItemToObject(in, "primary_range_deg", json::exact_array(range, 2));
    cJSON* world = cJSON_AddArrayToObject(in, "world_from_board");
    for (int i = 0; i < 4; ++i)
      cJSON_AddItemToArray(world, json::exact_array(imp.world_from_board.row(i).eval().data(), 4));
    cJSON_AddItemToObject(r, "isocentre_mm", json::exact_array(imp.isocentre.data(), 3));
  };
  file.views.views = file_views(imp.calibrated);
  file.holdout = TruthViewSet{};
  file.holdout->views = file_views(imp.holdout);
  return truth_file_json(file);
}

}  // namespace carm::fit
