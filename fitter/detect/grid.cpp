#include "detect/grid.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <deque>
#include <map>
#include <opencv2/calib3d.hpp>

namespace carm::fit::detail {

void link_nodes(std::vector<Node>* nodes, double w) {
  const double cos_tol = std::cos(12.0 * kDegToRad);
  const size_t N = nodes->size();
  for (size_t i = 0; i < N; ++i) {
    Node& a = (*nodes)[i];
    double best[4] = {1e30, 1e30, 1e30, 1e30};
    for (size_t j = 0; j < N; ++j) {
      if (j == i) continue;
      const Node& b = (*nodes)[j];
      const Eigen::Vector2d s = b.x - a.x;
      const double L2 = s.squaredNorm();
      if (L2 < 9 * w * w || L2 >= std::max({best[0], best[1], best[2], best[3]}) *
                                      std::max({best[0], best[1], best[2], best[3]}))
        continue;  // too close, or farther than every slot's best so far
      const double L = std::sqrt(L2);
      const Eigen::Vector2d sh = s / L;
      for (int k = 0; k < 2; ++k) {
        const double cs = sh.dot(a.e[k]);
        if (std::abs(cs) < cos_tol) continue;
        // b must carry a wire along the step too.
        if (std::max(std::abs(sh.dot(b.e[0])), std::abs(sh.dot(b.e[1]))) < cos_tol) continue;
        const int slot = 2 * k + (cs > 0 ? 0 : 1);
        if (L < best[slot]) {
          best[slot] = L;
          a.link[slot] = int(j);
        }
      }
    }
  }
  // A link that jumps over a missed crossing is much longer than the step before it on
  // the same wire or the step after it: drop it (spacing changes slowly under perspective).
  auto len = [&](int i, int s) {
    const int j = (*nodes)[size_t(i)].link[s];
    return j < 0 ? -1.0 : ((*nodes)[size_t(j)].x - (*nodes)[size_t(i)].x).norm();
  };
  std::vector<std::array<int, 4>> drop(N, {0, 0, 0, 0});
  for (size_t i = 0; i < N; ++i)
    for (int s = 0; s < 4; ++s) {
      const double L = len(int(i), s);
      if (L < 0) continue;
      const Node& a = (*nodes)[i];
      const int j = a.link[s];
      const Eigen::Vector2d st = ((*nodes)[size_t(j)].x - a.x) / L;
      double ref = 1e30;
      const double Lo = len(int(i), s ^ 1);
      if (Lo > 0) ref = std::min(ref, Lo);
      const Node& b = (*nodes)[size_t(j)];
      for (int t = 0; t < 4; ++t) {  // b's step onwards in the same direction
        const int k = b.link[t];
        if (k < 0) continue;
        const Eigen::Vector2d sb = (*nodes)[size_t(k)].x - b.x;
        if (sb.normalized().dot(st) > 0.9) ref = std::min(ref, sb.norm());
      }
      if (ref < 1e29 && L > 1.4 * ref) drop[i][size_t(s)] = 1;
    }
  for (size_t i = 0; i < N; ++i)
    for (int s = 0; s < 4; ++s)
      if (drop[i][size_t(s)]) (*nodes)[i].link[s] = -1;
  // Keep mutual links only.
  for (size_t i = 0; i < N; ++i)
    for (int s = 0; s < 4; ++s) {
      const int j = (*nodes)[i].link[s];
      if (j < 0) continue;
      bool back = false;
      for (int t = 0; t < 4; ++t) back = back || (*nodes)[size_t(j)].link[t] == int(i);
      if (!back) (*nodes)[i].link[s] = -1;
    }
}

namespace {

// Cuts every link of a node.
void isolate(std::vector<Node>* nodes, int i) {
  for (Node& n : *nodes)
    for (int& l : n.link)
      if (l == i) l = -1;
  for (int& l : (*nodes)[size_t(i)].link) l = -1;
}

// The largest component walked from any node; `contradictions` is that walk's count.
std::vector<int> largest_component(std::vector<Node>* nodes, int* contradictions) {
  std::vector<char> seen(nodes->size(), 0);
  std::vector<int> best;
  *contradictions = 0;
  for (size_t i = 0; i < nodes->size(); ++i) {
    if (seen[i]) continue;
    int cc = 0;
    std::vector<int> cmp = assign_grid(nodes, int(i), &cc);
    for (int j : cmp) seen[size_t(j)] = 1;
    if (cmp.size() > best.size()) {
      best = cmp;
      *contradictions = cc;
    }
  }
  return best;
}

}  // namespace

std::vector<int> assign_grid(std::vector<Node>* nodes, int start, int* contradictions,
                             std::vector<int>* bad) {
  for (Node& n : *nodes) n.assigned = false;
  std::vector<int> comp;
  std::deque<int> q;
  Node& s = (*nodes)[size_t(start)];
  s.assigned = true;
  s.gi = 0;
  s.gj = 0;
  s.ua = s.e[0];
  s.ub = s.e[1];
  if (s.ua.x() * s.ub.y() - s.ua.y() * s.ub.x() < 0) s.ub = -s.ub;
  q.push_back(start);
  *contradictions = 0;
  std::map<std::pair<int, int>, int> taken;
  taken[{0, 0}] = start;
  while (!q.empty()) {
    const int i = q.front();
    q.pop_front();
    comp.push_back(i);
    const Node a = (*nodes)[size_t(i)];
    for (int sl = 0; sl < 4; ++sl) {
      const int j = a.link[sl];
      if (j < 0) continue;
      Node& b = (*nodes)[size_t(j)];
      const Eigen::Vector2d st = (b.x - a.x).normalized();
      const double pa = st.dot(a.ua), pb = st.dot(a.ub);
      int di = 0, dj = 0;
      if (std::abs(pa) > std::abs(pb))
        di = pa > 0 ? 1 : -1;
      else
        dj = pb > 0 ? 1 : -1;
      const int gi = a.gi + di, gj = a.gj + dj;
      if (b.assigned) {
        if (b.gi != gi || b.gj != gj) {
          ++*contradictions;
          if (bad) {
            bad->push_back(i);
            bad->push_back(j);
          }
        }
        continue;
      }
      auto it = taken.find({gi, gj});
      if (it != taken.end()) {
        ++*contradictions;
        if (bad) {
          bad->push_back(j);
          bad->push_back(it->second);
        }
        continue;
      }
      b.assigned = true;
      b.gi = gi;
      b.gj = gj;
      taken[{gi, gj}] = j;
      // Orient b's directions like a's frame.
      const int ka = std::abs(b.e[0].dot(a.ua)) > std::abs(b.e[1].dot(a.ua)) ? 0 : 1;
      b.ua = b.e[ka].dot(a.ua) > 0 ? b.e[ka] : Eigen::Vector2d(-b.e[ka]);
      b.ub = b.e[1 - ka].dot(a.ub) > 0 ? b.e[1 - ka] : Eigen::Vector2d(-b.e[1 - ka]);
      q.push_back(j);
    }
  }
  return comp;
}

std::vector<int> consistent_grid(std::vector<Node>* nodes, int* contradictions) {
  std::vector<int> comp = largest_component(nodes, contradictions);
  for (int round = 0; round < 4 && comp.size() >= 9; ++round) {
    std::vector<int> bad;
    comp = assign_grid(nodes, comp[0], contradictions, &bad);
    if (*contradictions == 0) break;
    for (int b : bad) isolate(nodes, b);
    int ignored = 0;
    comp = largest_component(nodes, &ignored);
  }
  if (comp.size() >= 9) comp = assign_grid(nodes, comp[0], contradictions);
  return comp;
}

std::vector<int> drop_off_grid(const std::vector<Node>& nodes, const std::vector<int>& grid,
                               double tol) {
  if (grid.size() < 8) return grid;
  std::vector<double> steps;
  std::vector<cv::Point2f> from, to;
  for (int i : grid) {
    const Node& n = nodes[size_t(i)];
    from.emplace_back(float(n.gi), float(n.gj));
    to.emplace_back(float(n.x.x()), float(n.x.y()));
    for (int j : n.link)
      if (j >= 0 && nodes[size_t(j)].assigned) steps.push_back((nodes[size_t(j)].x - n.x).norm());
  }
  if (steps.empty()) return grid;
  std::vector<unsigned char> inlier;
  const cv::Mat H =
      cv::findHomography(from, to, cv::RANSAC, tol * median(steps), inlier, 2000, 0.999);
  if (H.empty()) return grid;
  std::vector<int> kept;
  for (size_t k = 0; k < grid.size(); ++k)
    if (inlier[k]) kept.push_back(grid[k]);
  return kept;
}

}  // namespace carm::fit::detail
