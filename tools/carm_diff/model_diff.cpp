#include "model_diff.hpp"

#include "truth/truth.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

namespace carm::fit {

namespace {

// Ranges that meet within this tolerance count as overlapping (a fixed-focal model's SID
// range is one value; two such models at the same SID agree to the blob's precision).
constexpr double kRangeTolerance = 1e-6;

std::string range_text(double lo, double hi, const char* unit) {
  std::ostringstream os;
  os << "[" << lo << ", " << hi << "] " << unit;
  return os.str();
}

void common_range(const std::string& what, const char* unit, double alo, double ahi, double blo,
                  double bhi, const ModelFile& a, const ModelFile& b, double* lo, double* hi) {
  *lo = std::max(alo, blo);
  *hi = std::min(ahi, bhi);
  if (*lo > *hi + kRangeTolerance)
    throw DiffRefusal("no common domain: " + a.path() + " is valid for " + what + " in " +
                      range_text(alo, ahi, unit) + ", " + b.path() + " in " +
                      range_text(blo, bhi, unit));
  if (*lo > *hi) *hi = *lo;
}

struct GridView {
  std::size_t sheet, cell;
  ViewGeometry ga, gb;
};

}  // namespace

ModelDiff diff_models(const ModelFile& a, const ModelFile& b, const DiffOptions& opt) {
  if (opt.n_alpha < 1 || opt.n_beta < 1)
    throw std::invalid_argument("diff_models: the grid needs at least 1 x 1 read-outs");
  const carm_info &ia = a.info(), &ib = b.info();
  if (ia.image_width != ib.image_width || ia.image_height != ib.image_height)
    throw DiffRefusal("different image sizes: " + a.path() + " is " +
                      std::to_string(ia.image_width) + " x " + std::to_string(ia.image_height) +
                      " px, " + b.path() + " is " + std::to_string(ib.image_width) + " x " +
                      std::to_string(ib.image_height) + " px; pixel differences need one detector");
  ModelDiff d;
  d.a_kind = a.kind_name();
  d.b_kind = b.kind_name();
  common_range("alpha", "deg", ia.alpha_min_deg, ia.alpha_max_deg, ib.alpha_min_deg,
               ib.alpha_max_deg, a, b, &d.alpha_min_deg, &d.alpha_max_deg);
  common_range("beta", "deg", ia.beta_min_deg, ia.beta_max_deg, ib.beta_min_deg,
               ib.beta_max_deg, a, b, &d.beta_min_deg, &d.beta_max_deg);
  common_range("the SID", "mm", ia.sid_min_mm, ia.sid_max_mm, ib.sid_min_mm, ib.sid_max_mm, a,
               b, &d.sid_min_mm, &d.sid_max_mm);
  d.isocentre = a.isocentre();
  const std::vector<Vec3> lattice = lattice_around(d.isocentre);

  const std::vector<double> sids =
      opt.sids.empty() ? even_steps(d.sid_min_mm, d.sid_max_mm, 3) : opt.sids;
  std::vector<GridView> views;
  for (std::size_t s = 0; s < sids.size(); ++s) {
    DiffSheet sheet;
    sheet.sid_mm = sids[s];
    sheet.alphas = even_steps(d.alpha_min_deg, d.alpha_max_deg, opt.n_alpha);
    sheet.betas = even_steps(d.beta_min_deg, d.beta_max_deg, opt.n_beta);
    for (double al : sheet.alphas)
      for (double be : sheet.betas) {
        DiffCell cell;
        cell.alpha_deg = al;
        cell.beta_deg = be;
        cell.sid_mm = sids[s];
        GridView g{s, sheet.cells.size(), {}, {}};
        cell.answered = a.view(al, be, sids[s], &g.ga) == CARM_OK &&
                        b.view(al, be, sids[s], &g.gb) == CARM_OK;
        if (cell.answered) views.push_back(g);
        sheet.cells.push_back(cell);
      }
    d.sheets.push_back(std::move(sheet));
  }
  if (views.empty()) {
    // Name the SIDs tried: the user's own --sid values are the likely culprit.
    std::string tried;
    for (double s : sids)
      tried += (tried.empty() ? "" : ", ") + std::to_string(std::lround(s));
    throw DiffRefusal("no read-out of the common domain that both " + a.path() + " and " +
                      b.path() + " answer at SID " + tried + " mm" +
                      (opt.sids.empty() ? " (a fixed-focal or per-view model answers only at "
                                          "its SIDs; pass --sid)"
                                        : " (--sid; a fixed-focal or per-view model answers "
                                          "only at its SIDs)"));
  }

  // B's world aligned to A's: the lattice is the "board", A's projections the observations.
  std::vector<PoseView> pose_views;
  for (const GridView& g : views) {
    PoseView pv;
    pv.P = g.gb.P;
    pv.K = g.gb.K;
    pv.R = g.gb.R;
    pv.t = g.gb.t;
    pv.board_mm = lattice;
    for (const Vec3& X : lattice) {
      Eigen::Vector2d uv;
      project(g.ga.P, X, &uv);  // the lattice lies in front of every source (+-100 mm)
      pv.uv.push_back(uv);
    }
    pose_views.push_back(std::move(pv));
  }
  if (opt.align) {
    const BoardPoseFit fit = fit_board_pose(pose_views);
    d.a_to_b = fit.pose;
    d.rms_px = fit.rms_px;
    d.aligned = true;
  }

  double sum2 = 0, n2 = 0;
  for (std::size_t k = 0; k < views.size(); ++k) {
    DiffCell& cell = d.sheets[views[k].sheet].cells[views[k].cell];
    const std::vector<Eigen::Vector2d> r = pose_residuals(pose_views[k], d.a_to_b);
    double s = 0;
    for (const Eigen::Vector2d& e : r) {
      const double px = std::isfinite(e.x()) ? e.norm() : HUGE_VAL;  // behind B's source
      s += px;
      sum2 += px * px;
      cell.max_px = std::max(cell.max_px, px);
    }
    n2 += static_cast<double>(r.size());
    cell.mean_px = s / static_cast<double>(r.size());
    cell.max_mm = px_to_iso_mm(cell.max_px, views[k].ga, d.isocentre);
    d.mean_px += cell.mean_px;
    if (cell.max_px > d.max_px || d.n_cells == 0) {
      d.max_px = cell.max_px;
      d.worst = cell;
    }
    d.max_mm = std::max(d.max_mm, cell.max_mm);
    ++d.n_cells;
  }
  d.mean_px /= static_cast<double>(d.n_cells);
  d.rms_px = std::sqrt(sum2 / n2);
  return d;
}

}  // namespace carm::fit
