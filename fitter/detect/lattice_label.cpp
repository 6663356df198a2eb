#include "detect/lattice_label.hpp"

#include <algorithm>
#include <cmath>
#include <deque>
#include <map>
#include <unordered_map>

#include "geometry/geometry.hpp"  // kPi, kDegToRad

namespace carm::fit {

namespace {


// Centres binned on a square grid, for nearest-neighbour queries near a position.
class Buckets {
 public:
  Buckets(const std::vector<Eigen::Vector2d>& c, double cell) : c_(c), cell_(cell) {
    for (size_t k = 0; k < c.size(); ++k) cells_[key(cell_of(c[k].x()), cell_of(c[k].y()))].push_back(int(k));
  }
  // The nearest centre within r of q other than `skip`, or -1.
  int nearest(const Eigen::Vector2d& q, double r, int skip = -1) const {
    const long long u0 = cell_of(q.x() - r), u1 = cell_of(q.x() + r);
    const long long v0 = cell_of(q.y() - r), v1 = cell_of(q.y() + r);
    int best = -1;
    double bd = r * r;
    for (long long v = v0; v <= v1; ++v)
      for (long long u = u0; u <= u1; ++u) {
        const auto it = cells_.find(key(u, v));
        if (it == cells_.end()) continue;
        for (int k : it->second) {
          const double d = (c_[k] - q).squaredNorm();
          if (k != skip && d <= bd) best = k, bd = d;
        }
      }
    return best;
  }
  // Every centre within r of q other than `skip`.
  std::vector<int> within(const Eigen::Vector2d& q, double r, int skip) const {
    std::vector<int> out;
    for (long long v = cell_of(q.y() - r); v <= cell_of(q.y() + r); ++v)
      for (long long u = cell_of(q.x() - r); u <= cell_of(q.x() + r); ++u) {
        const auto it = cells_.find(key(u, v));
        if (it == cells_.end()) continue;
        for (int k : it->second)
          if (k != skip && (c_[k] - q).squaredNorm() <= r * r) out.push_back(k);
      }
    return out;
  }

 private:
  long long cell_of(double x) const { return (long long)std::floor(x / cell_); }
  // Two cell indices in one key (unsigned: a negative index must not be shifted).
  static long long key(long long u, long long v) {
    return (long long)((unsigned long long)u << 32 ^ ((unsigned long long)v & 0xffffffffull));
  }
  const std::vector<Eigen::Vector2d>& c_;
  double cell_;
  std::unordered_map<long long, std::vector<int>> cells_;
};

double angle_diff(double a, double b) {
  double d = std::fmod(a - b, 2 * kPi);
  if (d > kPi) d -= 2 * kPi;
  if (d < -kPi) d += 2 * kPi;
  return std::abs(d);
}

}  // namespace

LatticeLabels label_lattice(const std::vector<Eigen::Vector2d>& c, LatticeKind kind,
                            const LatticeLabelOptions& opt) {
  LatticeLabels L;
  const int n = int(c.size());
  L.i.assign(n, LatticeLabels::kUnlabelled);
  L.j.assign(n, LatticeLabels::kUnlabelled);
  if (n < std::max(opt.min_labelled, 7)) {
    L.reason = "lattice refused: " + std::to_string(n) + " blobs, at least " +
               std::to_string(std::max(opt.min_labelled, 7)) + " needed";
    return L;
  }
  // Pitch: the median nearest-neighbour distance, bins sized from the mean area per blob.
  Eigen::Vector2d lo = c[0], hi = c[0], mean = Eigen::Vector2d::Zero();
  for (const Eigen::Vector2d& p : c) lo = lo.cwiseMin(p), hi = hi.cwiseMax(p), mean += p;
  mean /= n;
  const double spacing = std::sqrt(std::max((hi - lo).prod(), 1.0) / n);
  std::vector<double> nn;
  {
    const Buckets coarse(c, 1.5 * spacing);
    for (int k = 0; k < n; ++k) {
      const int m = coarse.nearest(c[k], 3 * spacing, k);
      if (m >= 0) nn.push_back((c[m] - c[k]).norm());
    }
  }
  if (nn.size() < size_t(n / 2)) {
    L.reason = "lattice refused: most blobs have no neighbour; not a lattice";
    return L;
  }
  std::nth_element(nn.begin(), nn.begin() + long(nn.size() / 2), nn.end());
  const double p = nn[nn.size() / 2];
  L.pitch_px = p;
  const Buckets B(c, p);
  const int degree = kind == LatticeKind::Hexagonal ? 6 : 4;
  const double step_angle = kind == LatticeKind::Hexagonal ? kPi / 3 : kPi / 2;
  // Seed: the blob nearest the centroid that has its full set of neighbours.
  std::vector<int> order(n);
  for (int k = 0; k < n; ++k) order[k] = k;
  std::sort(order.begin(), order.end(), [&](int a, int b) {
    return (c[a] - mean).squaredNorm() < (c[b] - mean).squaredNorm();
  });
  int seed = -1;
  for (int k : order) {
    const std::vector<int> nb = B.within(c[k], 1.25 * p, k);
    if (int(nb.size()) != degree) continue;
    // a1: the neighbour nearest the +u direction; a2: the one a step angle further on.
    int b1 = -1, b2 = -1;
    double d1 = 1e9, d2 = 1e9;
    for (int m : nb) {
      const Eigen::Vector2d o = c[m] - c[k];
      const double a = std::atan2(o.y(), o.x());
      if (angle_diff(a, 0) < d1) d1 = angle_diff(a, 0), b1 = m;
    }
    const Eigen::Vector2d o1 = c[b1] - c[k];
    const double a1 = std::atan2(o1.y(), o1.x());
    for (int m : nb) {
      const Eigen::Vector2d o = c[m] - c[k];
      const double d = angle_diff(std::atan2(o.y(), o.x()), a1 + step_angle);
      if (d < d2) d2 = d, b2 = m;
    }
    if (d2 > 12 * kDegToRad) continue;  // not this kind of lattice here
    seed = k;
    L.a1 = o1;
    L.a2 = c[b2] - c[k];
    break;
  }
  if (seed < 0) {
    L.reason = std::string("lattice refused: no blob near the centre has the ") +
               (kind == LatticeKind::Hexagonal ? "6 neighbours of a hexagonal" : "4 neighbours of a square") +
               " lattice at the measured pitch (" + std::to_string(p) + " px); wrong lattice kind?";
    return L;
  }
  // Breadth-first from the seed, each blob carrying the local lattice vectors it was
  // reached with, refreshed by the step just measured.
  std::vector<std::pair<int, int>> steps = {{1, 0}, {-1, 0}, {0, 1}, {0, -1}};
  if (kind == LatticeKind::Hexagonal) steps.insert(steps.end(), {{-1, 1}, {1, -1}});
  std::vector<Eigen::Vector2d> A1(n), A2(n);
  std::map<std::pair<int, int>, int> owner;
  std::deque<int> queue;
  L.i[seed] = 0, L.j[seed] = 0, A1[seed] = L.a1, A2[seed] = L.a2;
  owner[{0, 0}] = seed;
  queue.push_back(seed);
  while (!queue.empty()) {
    const int b = queue.front();
    queue.pop_front();
    for (const auto& [di, dj] : steps) {
      const Eigen::Vector2d pred = c[b] + di * A1[b] + dj * A2[b];
      const int m = B.nearest(pred, opt.tolerance * p, b);
      if (m < 0) continue;
      const int ti = L.i[b] + di, tj = L.j[b] + dj;
      if (L.i[m] != LatticeLabels::kUnlabelled) {
        if (L.i[m] != ti || L.j[m] != tj) ++L.n_contradictions;
        continue;
      }
      const auto it = owner.find({ti, tj});
      if (it != owner.end()) {  // another blob already holds this index
        ++L.n_contradictions;
        continue;
      }
      L.i[m] = ti, L.j[m] = tj;
      owner[{ti, tj}] = m;
      A1[m] = A1[b], A2[m] = A2[b];
      if (dj == 0) A1[m] = (c[m] - c[b]) / di;
      if (di == 0) A2[m] = (c[m] - c[b]) / dj;
      queue.push_back(m);
    }
  }
  L.n_labelled = int(owner.size());
  if (L.n_contradictions > 0) {
    L.reason = "lattice refused: " + std::to_string(L.n_contradictions) +
               " contradictions (a blob reached with two indices, or two blobs for one index); "
               "spurious or missing blobs between the holes?";
    return L;
  }
  if (L.n_labelled < opt.min_labelled) {
    L.reason = "lattice refused: only " + std::to_string(L.n_labelled) + " of " +
               std::to_string(n) + " blobs linked to the lattice (need " +
               std::to_string(opt.min_labelled) + ")";
    return L;
  }
  L.ok = true;
  return L;
}

}  // namespace carm::fit
