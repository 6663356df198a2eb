#include "detect/plate_label.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <deque>
#include <map>
#include <opencv2/calib3d.hpp>
#include <stdexcept>

#include "geometry/geometry.hpp"  // kRadToDeg

namespace carm::fit {

namespace {

constexpr double kOnNode = 0.15;    // of a step: an unlinked blob this close to a node is on it
constexpr double kOffNode = 0.25;   // of a step: an off-grid blob at least this far from nodes
constexpr double kMarkerMatch = 0.2;  // of a step: an off-grid blob this close to a marker is it

using Vec2 = Eigen::Vector2d;

std::string px(const Blob& b) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "(%.1f, %.1f)", b.u, b.v);
  return buf;
}

// The grid seen: blob -> integer node (i along the second basis vector, j along the first).
struct SeenGrid {
  std::map<std::pair<int, int>, int> node_blob;
  std::vector<int> blob_i, blob_j;  // per blob; kNone when not on the grid
  bool linked(int k) const { return blob_i[size_t(k)] != kNone; }
  static constexpr int kNone = -(1 << 30);
};

int nearest(const std::vector<Blob>& blobs, const Vec2& q, double tol, int except) {
  int best = -1;
  double bd = tol * tol;
  for (size_t k = 0; k < blobs.size(); ++k) {
    if (int(k) == except) continue;
    const double d2 = (Vec2(blobs[k].u, blobs[k].v) - q).squaredNorm();
    if (d2 < bd) bd = d2, best = int(k);
  }
  return best;
}

// Breadth-first through the neighbour links from `seed` with the local steps (a, b),
// which follow the links found (perspective and distortion change them slowly).
// Returns the number of contradictions (a blob reached at two nodes, a node at two blobs).
int link_grid(const std::vector<Blob>& blobs, int seed, const Vec2& a0, const Vec2& b0,
              double tolerance, SeenGrid* g) {
  g->blob_i.assign(blobs.size(), SeenGrid::kNone);
  g->blob_j.assign(blobs.size(), SeenGrid::kNone);
  g->node_blob.clear();
  struct Item {
    int k, i, j;
    Vec2 a, b;
  };
  std::deque<Item> queue{{seed, 0, 0, a0, b0}};
  g->blob_i[size_t(seed)] = 0, g->blob_j[size_t(seed)] = 0;
  g->node_blob[{0, 0}] = seed;
  int contradictions = 0;
  while (!queue.empty()) {
    const Item it = queue.front();
    queue.pop_front();
    const Vec2 p(blobs[size_t(it.k)].u, blobs[size_t(it.k)].v);
    const double tol = tolerance * std::min(it.a.norm(), it.b.norm());
    const struct {
      Vec2 step;
      int di, dj;
    } dirs[4] = {{it.a, 0, 1}, {-it.a, 0, -1}, {it.b, 1, 0}, {-it.b, -1, 0}};
    for (const auto& d : dirs) {
      const int k = nearest(blobs, p + d.step, tol, it.k);
      if (k < 0) continue;
      const int i = it.i + d.di, j = it.j + d.dj;
      const auto at = g->node_blob.find({i, j});
      if (g->linked(k)) {
        contradictions += g->blob_i[size_t(k)] != i || g->blob_j[size_t(k)] != j;
        continue;
      }
      if (at != g->node_blob.end()) {
        ++contradictions;
        continue;
      }
      const Vec2 link = Vec2(blobs[size_t(k)].u, blobs[size_t(k)].v) - p;
      Item next{k, i, j, it.a, it.b};
      if (d.dj) next.a = link * d.dj;
      if (d.di) next.b = link * d.di;
      g->blob_i[size_t(k)] = i, g->blob_j[size_t(k)] = j;
      g->node_blob[{i, j}] = k;
      queue.push_back(next);
    }
  }
  return contradictions;
}

// Candidate pairs of grid steps at a blob: links of 0.7 .. 3.5 times the typical neighbour
// distance, at 15 .. 165 degrees to each other, the second at most 3 times the first. An
// oblique view foreshortens one axis and shears the angle, so the plate's axes need not be
// the shortest links; the caller keeps the pair whose grid is most compact.
std::vector<std::pair<Vec2, Vec2>> bases_at(const std::vector<Blob>& blobs, int k, double d_nn) {
  const Vec2 p(blobs[size_t(k)].u, blobs[size_t(k)].v);
  std::vector<Vec2> links;
  for (size_t m = 0; m < blobs.size(); ++m) {
    const Vec2 v = Vec2(blobs[m].u, blobs[m].v) - p;
    if (int(m) != k && v.norm() >= 0.7 * d_nn && v.norm() <= 3.5 * d_nn) links.push_back(v);
  }
  std::sort(links.begin(), links.end(), [](const Vec2& x, const Vec2& y) { return x.norm() < y.norm(); });
  // Only the shortest link in each direction (2a and 3a are no steps).
  std::vector<Vec2> primitive;
  for (const Vec2& v : links)
    if (std::none_of(primitive.begin(), primitive.end(),
                     [&](const Vec2& w) { return v.normalized().dot(w.normalized()) > 0.98; }))
      primitive.push_back(v);
  links = primitive;
  std::vector<std::pair<Vec2, Vec2>> out;
  for (size_t i = 0; i < links.size() && i < 8; ++i)
    for (size_t j = i + 1; j < links.size() && j < 8; ++j)
      if (links[j].norm() <= 3 * links[i].norm() &&
          std::abs(links[j].normalized().dot(links[i].normalized())) < 0.97)
        out.push_back({links[i], links[j]});
  return out;
}

Eigen::Matrix3d homography(const std::vector<cv::Point2d>& from, const std::vector<cv::Point2d>& to) {
  const cv::Mat H = cv::findHomography(from, to, 0);
  Eigen::Matrix3d out = Eigen::Matrix3d::Identity();
  if (H.empty()) return out * 0.0;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) out(r, c) = H.at<double>(r, c);
  return out;
}

Vec2 apply(const Eigen::Matrix3d& H, const Vec2& x) {
  const Eigen::Vector3d h = H * Eigen::Vector3d(x.x(), x.y(), 1);
  return h.head<2>() / h.z();
}

double wrap_deg(double d) {
  d = std::fmod(d, 360.0);
  if (d > 180) d -= 360;
  if (d < -180) d += 360;
  return std::abs(d);
}

// A placement: plate node (r, c) = M (i, j) + t of the seen node (i, j).
struct Placement {
  int s = 0;  // index into the symmetries
  int tr = 0, tc = 0;
};

}  // namespace

void PlateLabelOptions::validate() const {
  auto bad = [](const std::string& w) { throw std::invalid_argument("plate label " + w); };
  if (!(link_tolerance > 0.05 && link_tolerance < 0.5)) bad("link_tolerance: must lie in (0.05, 0.5)");
  if (!(max_homography_step > 0 && max_homography_step < 0.5))
    bad("max_homography_step: must lie in (0, 0.5)");
  if (!(size_margin >= 0 && size_margin < 0.3)) bad("size_margin: must lie in [0, 0.3)");
  if (!(hint_margin_deg >= 0 && hint_margin_deg < 40)) bad("hint_margin_deg: must lie in [0, 40)");
  if (min_points < 4) bad("min_points: must be at least 4");
}

PlateLabelling label_plate(const std::vector<Blob>& blobs, const BeadPhantom& plate,
                           const PlateLabelOptions& opt) {
  opt.validate();
  if (plate.layout != BeadLayout::Plate)
    throw std::invalid_argument("label_plate: " + plate.name + " is not a plate");
  PlateLabelling out;
  auto refuse = [&](const std::string& why) {
    out.ok = false;
    out.reason = why;
    out.labels.clear();
    return out;
  };
  if (int(blobs.size()) < opt.min_points)
    return refuse(std::to_string(blobs.size()) + " blobs found, fewer than the " +
                  std::to_string(opt.min_points) + " a plate view needs");
  // 1. The grid from neighbours: the typical neighbour distance, a seed near the middle
  // with two steps at right angles, then breadth-first linking.
  std::vector<double> nn;
  for (size_t k = 0; k < blobs.size(); ++k) {
    double best = 1e300;
    for (size_t m = 0; m < blobs.size(); ++m)
      if (m != k) best = std::min(best, std::hypot(blobs[m].u - blobs[k].u, blobs[m].v - blobs[k].v));
    nn.push_back(best);
  }
  std::nth_element(nn.begin(), nn.begin() + nn.size() / 2, nn.end());
  const double d_nn = nn[nn.size() / 2];
  Vec2 mid(0, 0);
  for (const Blob& b : blobs) mid += Vec2(b.u, b.v) / double(blobs.size());
  std::vector<int> order(blobs.size());
  for (size_t k = 0; k < blobs.size(); ++k) order[k] = int(k);
  std::sort(order.begin(), order.end(), [&](int x, int y) {
    return (Vec2(blobs[size_t(x)].u, blobs[size_t(x)].v) - mid).norm() <
           (Vec2(blobs[size_t(y)].u, blobs[size_t(y)].v) - mid).norm();
  });
  // The seed: the first blob from the middle that has candidate steps; its grid: the
  // candidate whose linked nodes fill their bounding box best (the plate's own axes), ties
  // to the more nodes.
  SeenGrid g;
  int seed = -1;
  for (int k : order) {
    const auto bases = bases_at(blobs, k, d_nn);
    double best_fill = -1;
    int best_nodes = 0;
    for (const auto& [a, b] : bases) {
      SeenGrid t;
      if (link_grid(blobs, k, a, b, opt.link_tolerance, &t) > 0) continue;
      int i0 = 1 << 30, i1 = -(1 << 30), j0 = 1 << 30, j1 = -(1 << 30);
      for (const auto& [ij, m] : t.node_blob)
        i0 = std::min(i0, ij.first), i1 = std::max(i1, ij.first), j0 = std::min(j0, ij.second),
        j1 = std::max(j1, ij.second);
      const int n = int(t.node_blob.size());
      const double fill = double(n) / double((i1 - i0 + 1) * (j1 - j0 + 1));
      if (n >= 4 && (fill > best_fill + 1e-9 || (std::abs(fill - best_fill) <= 1e-9 && n > best_nodes)))
        best_fill = fill, best_nodes = n, g = t;
    }
    if (best_fill < 0) continue;
    seed = k;
    break;
  }
  if (seed < 0)
    return refuse("no blob has grid neighbours along two axes that link without contradiction: no grid");
  out.n_grid = int(g.node_blob.size());
  if (out.n_grid < opt.min_points)
    return refuse("only " + std::to_string(out.n_grid) + " blobs form a grid, fewer than " +
                  std::to_string(opt.min_points));
  // The seen grid (j, i) -> image: the frame every other blob is judged in.
  std::vector<cv::Point2d> gxy, gim;
  for (const auto& [ij, k] : g.node_blob) {
    gxy.emplace_back(ij.second, ij.first);
    gim.emplace_back(blobs[size_t(k)].u, blobs[size_t(k)].v);
  }
  const Eigen::Matrix3d Hg = homography(gxy, gim);
  if (Hg.isZero()) return refuse("the grid's homography is degenerate (the blobs lie on a line?)");
  const Eigen::Matrix3d Hg_inv = Hg.inverse();
  std::vector<double> steps;
  for (const auto& [ij, k] : g.node_blob) {
    const Vec2 p = apply(Hg, Vec2(ij.second, ij.first));
    steps.push_back((apply(Hg, Vec2(ij.second + 1, ij.first)) - p).norm());
    steps.push_back((apply(Hg, Vec2(ij.second, ij.first + 1)) - p).norm());
  }
  std::nth_element(steps.begin(), steps.begin() + steps.size() / 2, steps.end());
  out.grid_step_px = steps[steps.size() / 2];
  int i_min = 1 << 30, i_max = -(1 << 30), j_min = 1 << 30, j_max = -(1 << 30);
  for (const auto& [ij, k] : g.node_blob) {
    i_min = std::min(i_min, ij.first), i_max = std::max(i_max, ij.first);
    j_min = std::min(j_min, ij.second), j_max = std::max(j_max, ij.second);
    const Vec2 r = apply(Hg, Vec2(ij.second, ij.first)) - Vec2(blobs[size_t(k)].u, blobs[size_t(k)].v);
    if (r.norm() > opt.max_homography_step * out.grid_step_px)
      return refuse("grid blob " + px(blobs[size_t(k)]) + " lies " + std::to_string(r.norm()) +
                    " px from the grid's homography: not one plate grid");
  }
  // 2. The blobs left over: on a node the links missed, clearly between nodes (marker
  // candidates), or outside the grid (ignored).
  std::vector<std::pair<int, Vec2>> off_grid;  // blob, fractional (i, j)
  for (size_t k = 0; k < blobs.size(); ++k) {
    if (g.linked(int(k))) continue;
    const Vec2 f = apply(Hg_inv, Vec2(blobs[k].u, blobs[k].v));  // (j, i)
    const Vec2 ij(f.y(), f.x());
    if (ij.x() < i_min - 0.5 || ij.x() > i_max + 0.5 || ij.y() < j_min - 0.5 || ij.y() > j_max + 0.5)
      continue;
    const Vec2 node(std::round(ij.x()), std::round(ij.y()));
    const double off = (ij - node).norm();
    if (off < kOnNode) {
      const std::pair<int, int> key{int(node.x()), int(node.y())};
      if (g.node_blob.count(key))
        return refuse("two blobs on one grid node, " + px(blobs[k]) + " and " +
                      px(blobs[size_t(g.node_blob[key])]));
      g.node_blob[key] = int(k);
      g.blob_i[k] = key.first, g.blob_j[k] = key.second;
    } else if (off >= kOffNode) {
      off_grid.push_back({int(k), ij});
    } else {
      return refuse("blob " + px(blobs[k]) + " is neither on a grid node nor clearly off it");
    }
  }
  out.n_grid = int(g.node_blob.size());
  out.n_off_grid = int(off_grid.size());
  // 3. Size classes of the grid blobs against the plate's bead sizes (ratios to the common one).
  const double d0 = plate_bead_diameter(plate);
  std::vector<double> expected = {1.0};
  for (const Bead& b : plate.beads) {
    int r, c;
    if (!plate_node_of(plate, b, &r, &c) || !is_marker(plate, b)) continue;
    const double e = b.diameter_mm / d0;
    if (std::none_of(expected.begin(), expected.end(), [&](double x) { return std::abs(x - e) < 1e-9; }))
      expected.push_back(e);
  }
  std::vector<double> diam;
  for (const auto& [ij, k] : g.node_blob) diam.push_back(blobs[size_t(k)].diameter_px);
  std::nth_element(diam.begin(), diam.begin() + diam.size() / 2, diam.end());
  const double d_med = diam[diam.size() / 2];
  const bool use_sizes = plate.orientation == PlateOrientation::Markers;
  std::map<std::pair<int, int>, double> seen_size;  // node -> expected ratio it matched
  for (const auto& [ij, k] : g.node_blob) {
    if (!use_sizes) break;
    const double ratio = blobs[size_t(k)].diameter_px / d_med;
    std::vector<double> e = expected;
    std::sort(e.begin(), e.end(), [&](double x, double y) {
      return std::abs(std::log(ratio / x)) < std::abs(std::log(ratio / y));
    });
    if (e.size() > 1) {
      // Its distance from the threshold between its class and the next, in log units.
      const double threshold = std::sqrt(e[0] * e[1]);
      if (std::abs(std::log(ratio / threshold)) < std::log(1 + opt.size_margin))
        return refuse("blob " + px(blobs[size_t(k)]) + " (" + std::to_string(ratio) +
                      " times the common size) is neither clearly a marker nor clearly not");
    }
    if (std::abs(std::log(ratio / e[0])) > std::log(1.25))
      return refuse("blob " + px(blobs[size_t(k)]) + " is " + std::to_string(ratio) +
                    " times the common size, which matches no bead size of the plate");
    seen_size[ij] = e[0];
    out.n_markers_seen += std::abs(e[0] - 1.0) > 1e-9;
  }
  out.n_markers_seen += int(off_grid.size());
  // 4. The plate's side: node classes and off-grid markers in plate grid coordinates.
  const int R = plate.grid.rows, C = plate.grid.cols;
  std::map<std::pair<int, int>, std::pair<double, int>> plate_node;  // (r, c) -> ratio, bead id
  std::vector<std::pair<Vec2, int>> plate_off;                       // (r, c) fractional, id
  for (const Bead& b : plate.beads) {
    int r, c;
    if (plate_node_of(plate, b, &r, &c)) {
      plate_node[{r, c}] = {is_marker(plate, b) ? b.diameter_mm / d0 : 1.0, b.id};
    } else {
      const Vec2 f = (b.position_mm.head<2>() - plate.grid.origin_mm) / plate.grid.pitch_mm;
      plate_off.push_back({Vec2(f.y(), f.x()), b.id});
    }
  }
  const std::vector<std::array<int, 4>> D4 = grid_symmetries(1, 1);  // all 8 of the square
  auto to_plate = [&](const Placement& pl, const Vec2& ij) {
    const auto& M = D4[size_t(pl.s)];
    return Vec2(M[0] * ij.x() + M[1] * ij.y() + pl.tr, M[2] * ij.x() + M[3] * ij.y() + pl.tc);
  };
  auto to_seen = [&](const Placement& pl, const Vec2& rc) {  // M orthogonal: M^-1 = M^T
    const auto& M = D4[size_t(pl.s)];
    const Vec2 d(rc.x() - pl.tr, rc.y() - pl.tc);
    return Vec2(M[0] * d.x() + M[2] * d.y(), M[1] * d.x() + M[3] * d.y());
  };
  std::vector<Placement> fits;
  for (int s = 0; s < int(D4.size()); ++s) {
    // Translations that keep every seen node on the plate.
    int r_lo = 1 << 30, r_hi = -(1 << 30), c_lo = 1 << 30, c_hi = -(1 << 30);
    for (const auto& [ij, k] : g.node_blob) {
      const Vec2 rc = to_plate({s, 0, 0}, Vec2(ij.first, ij.second));
      r_lo = std::min(r_lo, int(rc.x())), r_hi = std::max(r_hi, int(rc.x()));
      c_lo = std::min(c_lo, int(rc.y())), c_hi = std::max(c_hi, int(rc.y()));
    }
    for (int tr = -r_lo; tr <= R - 1 - r_hi; ++tr)
      for (int tc = -c_lo; tc <= C - 1 - c_hi; ++tc) {
        const Placement pl{s, tr, tc};
        bool fits_all = true;
        for (const auto& [ij, ratio] : seen_size) {
          const Vec2 rc = to_plate(pl, Vec2(ij.first, ij.second));
          fits_all = fits_all &&
                     std::abs(plate_node.at({int(rc.x()), int(rc.y())}).first - ratio) < 1e-9;
        }
        if (plate.orientation == PlateOrientation::Markers) {
          // Every off-grid blob is a marker of the plate, and every marker of the plate
          // between four seen nodes was seen.
          for (const auto& [k, ij] : off_grid) {
            const Vec2 rc = to_plate(pl, ij);
            fits_all = fits_all && std::any_of(plate_off.begin(), plate_off.end(), [&](const auto& m) {
                         return (m.first - rc).norm() < kMarkerMatch;
                       });
          }
          for (const auto& [rc, id] : plate_off) {
            const Vec2 ij = to_seen(pl, rc);
            bool enclosed = true;
            for (int di = 0; di < 2; ++di)
              for (int dj = 0; dj < 2; ++dj)
                enclosed = enclosed && g.node_blob.count({int(std::floor(ij.x())) + di,
                                                          int(std::floor(ij.y())) + dj});
            if (!enclosed) continue;
            fits_all = fits_all && std::any_of(off_grid.begin(), off_grid.end(), [&](const auto& o) {
                         return (o.second - ij).norm() < kMarkerMatch;
                       });
          }
        }
        if (fits_all) fits.push_back(pl);
      }
  }
  // 5. Symmetric plates: the hint picks among the placements.
  auto axis_deg = [&](const Placement& pl, const Vec2& drc) {
    const Vec2 centre(0.5 * (R - 1), 0.5 * (C - 1));
    const Vec2 a = to_seen(pl, centre), b = to_seen(pl, centre + 0.5 * drc);
    const Vec2 pa = apply(Hg, Vec2(a.y(), a.x())), pb = apply(Hg, Vec2(b.y(), b.x()));
    return std::atan2(pb.y() - pa.y(), pb.x() - pa.x()) * kRadToDeg;
  };
  if (plate.orientation == PlateOrientation::Symmetry) {
    // Each placement's worse axis against the hint; the best is taken only when it is
    // within 45 deg and every other is at least 2 hint margins worse.
    std::vector<std::pair<double, Placement>> scored;
    for (const Placement& pl : fits) {
      const double ex = wrap_deg(axis_deg(pl, Vec2(0, 1)) - plate.hint.x_towards_deg);
      const double ey = wrap_deg(axis_deg(pl, Vec2(1, 0)) - plate.hint.y_towards_deg);
      scored.push_back({std::max(ex, ey), pl});
    }
    std::sort(scored.begin(), scored.end(), [](const auto& x, const auto& y) { return x.first < y.first; });
    if (scored.empty() || scored[0].first >= 45)
      return refuse(scored.empty() ? "the grid seen does not fit on the plate"
                                   : "no placement of the plate matches the hint's axis directions "
                                     "(the best is " + std::to_string(int(scored[0].first)) + " deg off)");
    if (scored.size() > 1 && scored[1].first < scored[0].first + 2 * opt.hint_margin_deg) {
      out.placements = 2;
      if (scored[1].second.s == scored[0].second.s)
        return refuse("several placements of the symmetric plate fit the " + std::to_string(out.n_grid) +
                      " grid blobs seen: the whole " + std::to_string(R) + " x " + std::to_string(C) +
                      " grid must be in view");
      return refuse("two placements lie " + std::to_string(int(scored[0].first)) + " and " +
                    std::to_string(int(scored[1].first)) +
                    " deg from the hint's axes: too close to tell");
    }
    fits = {scored[0].second};
  }
  out.placements = int(fits.size());
  if (fits.empty())
    return refuse("no placement of the plate fits the markers seen (" +
                  std::to_string(out.n_markers_seen) + " markers among " +
                  std::to_string(out.n_grid + out.n_off_grid) + " blobs)");
  if (fits.size() > 1)
    return refuse(std::to_string(fits.size()) + " placements of the plate fit the " +
                  std::to_string(out.n_grid) + " grid blobs and " +
                  std::to_string(out.n_markers_seen) + " markers seen: ambiguous (a marker out of view?)");
  // 6. Labels, and the check that they fit one plate -> image homography.
  const Placement pl = fits.front();
  out.symmetry = pl.s;
  for (const auto& [ij, k] : g.node_blob) {
    const Vec2 rc = to_plate(pl, Vec2(ij.first, ij.second));
    const int r = int(rc.x()), c = int(rc.y());
    out.labels.push_back({plate_node.at({r, c}).second, k, r, c});
  }
  for (const auto& [k, ij] : off_grid) {
    const Vec2 rc = to_plate(pl, ij);
    for (const auto& [m, id] : plate_off)
      if ((m - rc).norm() < kMarkerMatch) out.labels.push_back({id, k, -1, -1});
  }
  if (int(out.labels.size()) < opt.min_points)
    return refuse("only " + std::to_string(out.labels.size()) + " beads labelled, fewer than " +
                  std::to_string(opt.min_points));
  std::map<int, Eigen::Vector3d> X = bead_points(plate);
  std::vector<cv::Point2d> xy, im;
  for (const PlateLabel& l : out.labels) {
    xy.emplace_back(X.at(l.id).x(), X.at(l.id).y());
    im.emplace_back(blobs[size_t(l.blob)].u, blobs[size_t(l.blob)].v);
  }
  const Eigen::Matrix3d H = homography(xy, im);
  if (H.isZero()) return refuse("the labelled beads' homography is degenerate");
  double ss = 0;
  for (size_t m = 0; m < xy.size(); ++m) {
    const double e = (apply(H, Vec2(xy[m].x, xy[m].y)) - Vec2(im[m].x, im[m].y)).norm();
    ss += e * e;
    out.homography_max_px = std::max(out.homography_max_px, e);
  }
  out.homography_rms_px = std::sqrt(ss / double(xy.size()));
  if (out.homography_max_px > opt.max_homography_step * out.grid_step_px)
    return refuse("a labelled bead lies " + std::to_string(out.homography_max_px) +
                  " px from the plate's homography: the labelling contradicts itself");
  out.ok = true;
  return out;
}

}  // namespace carm::fit
