#include "detect/detect.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <deque>
#include <limits>
#include <map>
#include <numeric>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include "imageio/imageio.hpp"

namespace carm::fit {

void DetectOptions::validate() const {
  auto bad = [](const char* w) { throw std::invalid_argument(std::string("detect option ") + w); };
  if (!(wire_width_px >= 0) || wire_width_px > 100) bad("wire_width_px must be 0 (auto) or 0..100");
  if (!(min_contrast_sigma > 0)) bad("min_contrast_sigma must be > 0");
  if (min_cells < 9) bad("min_cells must be >= 9");
  if (!(max_homography_px > 0)) bad("max_homography_px must be > 0");
  if (min_points < 4) bad("min_points must be >= 4");
}

namespace {

constexpr double kPi = 3.14159265358979323846;

// Bilinear sample of a CV_32F image; clamps at the border.
inline float sample(const cv::Mat& g, double x, double y) {
  x = std::clamp(x, 0.0, g.cols - 1.001);
  y = std::clamp(y, 0.0, g.rows - 1.001);
  const int x0 = int(x), y0 = int(y);
  const float ax = float(x - x0), ay = float(y - y0);
  const float* r0 = g.ptr<float>(y0);
  const float* r1 = g.ptr<float>(y0 + 1);
  return (1 - ay) * ((1 - ax) * r0[x0] + ax * r0[x0 + 1]) +
         ay * ((1 - ax) * r1[x0] + ax * r1[x0 + 1]);
}

double median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

// Robust noise sigma of an image from horizontal pixel differences.
double noise_sigma(const cv::Mat& f) {
  std::vector<double> d;
  d.reserve(size_t(f.rows) * f.cols / 4 + 1);
  for (int y = 0; y < f.rows; y += 4) {
    const float* r = f.ptr<float>(y);
    for (int x = 0; x + 1 < f.cols; x += 3) d.push_back(std::abs(double(r[x + 1]) - r[x]));
  }
  return 1.4826 * median(d) / std::sqrt(2.0);
}

struct Node {
  Eigen::Vector2d x;
  Eigen::Vector2d e[2];            // unit directions of the two wires
  double depth = 0;                // arm darkness below the local background
  double base = 0;                 // local background level
  double rms = 0;                  // local line-fit residual
  double prof_sigma = 0;           // second moment of the wire profile, px
  int link[4] = {-1, -1, -1, -1};  // neighbour along +e0, -e0, +e1, -e1
  bool assigned = false;
  int gi = 0, gj = 0;
  Eigen::Vector2d ua, ub;  // oriented frame in grid coordinates
};

struct Ctx {
  const DetectOptions* opt;
  cv::Mat g;         // smoothed image, wires dark
  double w = 3;      // wire width px
  double sig_g = 1;  // noise sigma of g
};

// The ring test: the two wire directions through a candidate, or false.
bool ring_test(const Ctx& c, Eigen::Vector2d x, Node* out) {
  const int N = 72;
  const double r = std::max(5.0, 2.5 * c.w);
  if (x.x() < r + 1 || x.y() < r + 1 || x.x() > c.g.cols - 2 - r || x.y() > c.g.rows - 2 - r)
    return false;
  double p[N];
  for (int k = 0; k < N; ++k) {
    const double t = 2 * kPi * k / N;
    p[k] = sample(c.g, x.x() + r * std::cos(t), x.y() + r * std::sin(t));
  }
  std::vector<double> pv(p, p + N);
  const double base = median(pv);
  const int H = N / 2;
  double q[H];
  for (int k = 0; k < H; ++k) q[k] = 0.5 * (p[k] + p[k + H]);
  // Deepest dip, then the deepest at least 25 degrees away (period 180 degrees).
  int a = int(std::min_element(q, q + H) - q);
  const int sep = int(25.0 / 180.0 * H + 0.5);
  int b = -1;
  for (int k = 0; k < H; ++k) {
    int d = std::abs(k - a);
    d = std::min(d, H - d);
    if (d < sep) continue;
    const bool local_min = q[k] <= q[(k + 1) % H] && q[k] <= q[(k + H - 1) % H];
    if (local_min && (b < 0 || q[k] < q[b])) b = k;
  }
  if (b < 0) return false;
  const double need = c.opt->min_contrast_sigma * c.sig_g;
  double depth[2];
  int idx[2] = {a, b};
  double ang[2];
  for (int i = 0; i < 2; ++i) {
    const int k = idx[i];
    depth[i] = base - q[k];
    // Both arms of the wire must be dark on their own.
    if (base - p[k] < 0.5 * depth[i] || base - p[k + H] < 0.5 * depth[i]) return false;
    if (depth[i] < need) return false;
    const double y0 = q[(k + H - 1) % H], y1 = q[k], y2 = q[(k + 1) % H];
    const double den = y0 - 2 * y1 + y2;
    const double off = den > 0 ? 0.5 * (y0 - y2) / den : 0.0;
    ang[i] = (k + std::clamp(off, -0.5, 0.5)) * 2 * kPi / N;
  }
  // Between the arms the ring must come back up to the background: not a blob.
  for (int i = 0; i < 2; ++i) {
    const int k0 = std::min(a, b), k1 = std::max(a, b);
    const int mid = i == 0 ? (k0 + k1) / 2 : ((k1 + k0 + H) / 2) % H;
    if (base - q[mid] > 0.35 * std::min(depth[0], depth[1])) return false;
  }
  out->x = x;
  out->e[0] = Eigen::Vector2d(std::cos(ang[0]), std::sin(ang[0]));
  out->e[1] = Eigen::Vector2d(std::cos(ang[1]), std::sin(ang[1]));
  out->depth = 0.5 * (depth[0] + depth[1]);
  out->base = base;
  return true;
}

// Fits the wire through `x` along `e` from its cross-section centroids at distances
// r1..r2 on both sides. Returns the line as point + direction; false if too few samples.
bool fit_wire(const Ctx& c, const Node& n, int which, double r1, double r2, Eigen::Vector2d* pt,
              Eigen::Vector2d* dir, double* rms, double* psig) {
  const Eigen::Vector2d e = n.e[which];
  const Eigen::Vector2d nn(-e.y(), e.x());
  const double h = std::max(3.0, 1.5 * c.w), ds = 0.5;
  std::vector<double> ts, ss;
  double m2 = 0, m0 = 0;
  for (double t = -r2; t <= r2; t += 1.0) {
    if (std::abs(t) < r1) continue;
    // Profiles that leave the image would be read from clamped pixels: skip them.
    const Eigen::Vector2d mid = n.x + t * e;
    const double m = h + 2.0;
    if (mid.x() < m || mid.y() < m || mid.x() > c.g.cols - 1 - m || mid.y() > c.g.rows - 1 - m)
      continue;
    double s0 = 0;
    bool good = true;
    double cen = 0;
    for (int it = 0; it < 2 && good; ++it) {
      double sw = 0, sws = 0, sws2 = 0;
      for (double s = -h; s <= h + 1e-9; s += ds) {
        const Eigen::Vector2d q = n.x + t * e + (s0 + s) * nn;
        const double d = n.base - sample(c.g, q.x(), q.y());
        if (d > 0) {
          sw += d;
          sws += d * s;
          sws2 += d * s * s;
        }
      }
      if (sw <= 0) {
        good = false;
        break;
      }
      cen = sws / sw;
      if (it == 1) {
        m2 += sws2 - sws * sws / sw;
        m0 += sw;
      }
      s0 += cen;
      if (std::abs(s0) > h) good = false;
    }
    if (!good) continue;
    ts.push_back(t);
    ss.push_back(s0);
  }
  if (ts.size() < 6) return false;
  // Least squares s = a + b t, then one pass without the samples beyond 3 sigma.
  double a = 0, b = 0, res = 0;
  for (int pass = 0; pass < 2; ++pass) {
    double St = 0, Ss = 0, Stt = 0, Sts = 0, N = 0;
    for (size_t i = 0; i < ts.size(); ++i) {
      if (pass == 1 && std::abs(ss[i] - a - b * ts[i]) > std::max(3 * res, 0.3)) continue;
      St += ts[i];
      Ss += ss[i];
      Stt += ts[i] * ts[i];
      Sts += ts[i] * ss[i];
      N += 1;
    }
    const double den = N * Stt - St * St;
    if (N < 6 || den <= 0) return false;
    b = (N * Sts - St * Ss) / den;
    a = (Ss - b * St) / N;
    double r2s = 0;
    for (size_t i = 0; i < ts.size(); ++i) r2s += std::pow(ss[i] - a - b * ts[i], 2);
    res = std::sqrt(r2s / double(ts.size()));
  }
  *pt = n.x + a * nn;
  *dir = (e + b * nn).normalized();
  *rms = res;
  *psig = m0 > 0 ? std::sqrt(std::max(0.0, m2 / m0)) : 0;
  return true;
}

bool intersect(const Eigen::Vector2d& p1, const Eigen::Vector2d& d1, const Eigen::Vector2d& p2,
               const Eigen::Vector2d& d2, Eigen::Vector2d* x) {
  const double den = d1.x() * d2.y() - d1.y() * d2.x();
  if (std::abs(den) < 0.2) return false;  // lines closer than ~11 degrees
  const Eigen::Vector2d w = p2 - p1;
  const double t = (w.x() * d2.y() - w.y() * d2.x()) / den;
  *x = p1 + t * d1;
  return true;
}

// Refines a node's position from two local line fits; r2 limits the arms' reach.
bool refine(const Ctx& c, Node* n, double r2_0, double r2_1) {
  const double sin_ang = std::abs(n->e[0].x() * n->e[1].y() - n->e[0].y() * n->e[1].x());
  if (sin_ang < 0.2) return false;
  const double h = std::max(3.0, 1.5 * c.w);
  const double r1 = (h + c.w) / sin_ang + 1.0;
  for (int pass = 0; pass < 2; ++pass) {
    Eigen::Vector2d p[2], d[2];
    double rms[2], ps[2];
    const double r2[2] = {r2_0, r2_1};
    for (int i = 0; i < 2; ++i) {
      if (r2[i] < r1 + 4) return false;
      if (!fit_wire(c, *n, i, r1, r2[i], &p[i], &d[i], &rms[i], &ps[i])) return false;
    }
    Eigen::Vector2d x;
    if (!intersect(p[0], d[0], p[1], d[1], &x)) return false;
    if ((x - n->x).norm() > 0.75 * c.w + 1.0) return false;
    n->x = x;
    n->e[0] = d[0];
    n->e[1] = d[1];
    n->rms = std::sqrt(0.5 * (rms[0] * rms[0] + rms[1] * rms[1]));
    n->prof_sigma = 0.5 * (ps[0] + ps[1]);
  }
  return true;
}

// The 8 symmetries as signed permutations of (gi, gj).
Eigen::Matrix2i symmetry_matrix(int s) {
  Eigen::Matrix2i A;
  if (s < 4)
    A << 1, 0, 0, 1;
  else
    A << 0, 1, 1, 0;
  const int sg[4][2] = {{1, 1}, {1, -1}, {-1, 1}, {-1, -1}};
  A.row(0) *= sg[s & 3][0];
  A.row(1) *= sg[s & 3][1];
  return A;
}

struct Stage1 {
  std::vector<Node> nodes;
  int candidates = 0;
};

Stage1 find_crossings(const Ctx& c) {
  Stage1 out;
  cv::Mat gxx, gyy, gxy;
  cv::Sobel(c.g, gxx, CV_32F, 2, 0, 3);
  cv::Sobel(c.g, gyy, CV_32F, 0, 2, 3);
  cv::Sobel(c.g, gxy, CV_32F, 1, 1, 3);
  cv::Mat R(c.g.size(), CV_32F);
  for (int y = 0; y < R.rows; ++y) {
    const float *a = gxx.ptr<float>(y), *b = gyy.ptr<float>(y), *d = gxy.ptr<float>(y);
    float* r = R.ptr<float>(y);
    for (int x = 0; x < R.cols; ++x) {
      const float m = 0.5f * (a[x] + b[x]),
                  q = std::sqrt(0.25f * (a[x] - b[x]) * (a[x] - b[x]) + d[x] * d[x]);
      r[x] = m - q;  // smaller eigenvalue: large only where dark in every direction
    }
  }
  cv::Mat dil;
  const int k = 2 * int(std::max(2.0, c.w)) + 1;
  cv::dilate(R, dil, cv::getStructuringElement(cv::MORPH_RECT, cv::Size(k, k)));
  std::vector<double> rv;
  for (int y = 0; y < R.rows; y += 5)
    for (int x = 0; x < R.cols; x += 4) rv.push_back(std::abs(R.at<float>(y, x)));
  const double thr = 6.0 * 1.4826 * median(rv) + 1e-12;
  const int border = int(std::max(6.0, 3 * c.w));
  for (int y = border; y < R.rows - border; ++y) {
    const float* r = R.ptr<float>(y);
    const float* m = dil.ptr<float>(y);
    for (int x = border; x < R.cols - border; ++x) {
      if (r[x] < thr || r[x] < m[x]) continue;
      ++out.candidates;
      Node n;
      if (ring_test(c, Eigen::Vector2d(x, y), &n)) out.nodes.push_back(n);
    }
  }
  return out;
}

// Links each node to its nearest neighbour along each of its four half-directions.
void link_nodes(std::vector<Node>* nodes, double w) {
  const double cos_tol = std::cos(12.0 * kPi / 180.0);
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

// Cuts every link of a node.
void isolate(std::vector<Node>* nodes, int i) {
  for (Node& n : *nodes)
    for (int& l : n.link)
      if (l == i) l = -1;
  for (int& l : (*nodes)[size_t(i)].link) l = -1;
}

// Grid coordinates by breadth-first search from `start`; returns the nodes reached and
// counts contradictions (a link whose step disagrees with the coordinates).
std::vector<int> assign_grid(std::vector<Node>* nodes, int start, int* contradictions,
                             std::vector<int>* bad = nullptr) {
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

struct Cell {
  int gi, gj;
  double dark;
  int bit = -1;  // -1 unknown
};

}  // namespace

ViewDetection detect_view(const cv::Mat& image, const Board& board, const DetectOptions& opt) {
  opt.validate();
  ViewDetection det;
  if (image.empty() || image.channels() != 1) {
    det.reason = "not a single-channel image";
    return det;
  }
  cv::Mat f;
  image.convertTo(f, CV_32F);
  if (!opt.wires_dark) f = -f;
  Ctx c;
  c.opt = &opt;
  const double sf = noise_sigma(f);
  double w = opt.wire_width_px > 0 ? opt.wire_width_px : 3.0;
  Stage1 s1;
  std::vector<int> comp;
  for (int attempt = 0; attempt < 2; ++attempt) {
    c.w = w;
    const double sigma = std::max(0.8, 0.5 * w);
    cv::GaussianBlur(f, c.g, cv::Size(0, 0), sigma, sigma, cv::BORDER_REPLICATE);
    c.sig_g = std::max(1e-6, sf / (2 * std::sqrt(kPi) * sigma));
    s1 = find_crossings(c);
    det.n_candidates = s1.candidates;
    std::vector<Node>& nodes = s1.nodes;
    if (nodes.size() < 9) break;
    link_nodes(&nodes, w);
    // Largest grid component, from the best-linked nodes.
    comp.clear();
    int contradictions = 0;
    std::vector<int> order(nodes.size());
    std::iota(order.begin(), order.end(), 0);
    std::vector<char> seen(nodes.size(), 0);
    int best_contra = 0;
    for (int i : order) {
      if (seen[size_t(i)]) continue;
      int cc = 0;
      std::vector<int> cmp = assign_grid(&nodes, i, &cc);
      for (int j : cmp) seen[size_t(j)] = 1;
      if (cmp.size() > comp.size()) {
        comp = cmp;
        best_contra = cc;
      }
    }
    contradictions = best_contra;
    // Contradictions: cut the nodes involved loose (a lost point, never a wrong label) and
    // search again, a few rounds.
    for (int round = 0; round < 4 && comp.size() >= 9; ++round) {
      std::vector<int> bad;
      const int start = comp[0];
      comp = assign_grid(&nodes, start, &contradictions, &bad);
      if (contradictions == 0) break;
      for (int b : bad) isolate(&nodes, b);
      std::vector<int> best_comp;
      std::fill(seen.begin(), seen.end(), 0);
      for (int i : order) {
        if (seen[size_t(i)]) continue;
        int cc = 0;
        std::vector<int> cmp = assign_grid(&nodes, i, &cc);
        for (int j : cmp) seen[size_t(j)] = 1;
        if (cmp.size() > best_comp.size()) best_comp = cmp;
      }
      comp = best_comp;
    }
    if (comp.size() >= 9) comp = assign_grid(&nodes, comp[0], &contradictions);
    if (contradictions > 0) {
      det.reason = "the crossings' neighbour graph contradicts a grid (" +
                   std::to_string(contradictions) + " inconsistent links)";
      det.n_crossings = int(nodes.size());
      return det;
    }
    // Refine every grid node with arms reaching 70% of the way to its neighbours.
    std::vector<int> kept;
    std::vector<double> psig;
    for (int i : comp) {
      Node& n = nodes[size_t(i)];
      double reach[2] = {1e30, 1e30};
      for (int sl = 0; sl < 4; ++sl) {
        const int j = n.link[sl];
        if (j < 0 || !nodes[size_t(j)].assigned) continue;
        const Eigen::Vector2d st = nodes[size_t(j)].x - n.x;
        const int k =
            std::abs(st.normalized().dot(n.e[0])) > std::abs(st.normalized().dot(n.e[1])) ? 0 : 1;
        reach[k] = std::min(reach[k], st.norm());
      }
      // A node with no neighbour along a wire borrows the other wire's spacing.
      if (reach[0] > 1e29) reach[0] = reach[1];
      if (reach[1] > 1e29) reach[1] = reach[0];
      if (reach[0] > 1e29) continue;
      const Eigen::Vector2d keep_e0 = n.e[0], keep_e1 = n.e[1], keep_x = n.x;
      if (refine(c, &n, 0.7 * reach[0], 0.7 * reach[1])) {
        kept.push_back(i);
        psig.push_back(n.prof_sigma);
      } else {
        n.x = keep_x;
        n.e[0] = keep_e0;
        n.e[1] = keep_e1;
        n.assigned = false;
      }
    }
    comp = kept;
    det.n_crossings = int(nodes.size());
    det.wire_width_px = w;
    if (opt.wire_width_px > 0 || comp.size() < 9) break;
    // The blurred profile's second moment gives the width; redo once if far off.
    const double sd = median(psig);
    const double w_est = std::max(1.5, 2.355 * std::sqrt(std::max(0.0, sd * sd - sigma * sigma)));
    // Only a clearly wider wire is acted on: the estimate is biased low for thin wires.
    if (w_est < 1.6 * w) break;
    w = w_est;
  }
  std::vector<Node>& nodes = s1.nodes;
  det.n_grid = int(comp.size());
  if (comp.size() < 9) {
    det.reason = "no wire grid found (" + std::to_string(s1.nodes.size()) +
                 " crossing-like spots, " + std::to_string(comp.size()) + " on a grid)";
    return det;
  }
  std::map<std::pair<int, int>, int> at;
  for (int i : comp) at[{nodes[size_t(i)].gi, nodes[size_t(i)].gj}] = i;
  // Cells with four corners: darkness at the projective centre vs the cell's background.
  std::vector<Cell> cells;
  for (const auto& [key, i] : at) {
    auto c01 = at.find({key.first, key.second + 1}), c10 = at.find({key.first + 1, key.second}),
         c11 = at.find({key.first + 1, key.second + 1});
    if (c01 == at.end() || c10 == at.end() || c11 == at.end()) continue;
    const Eigen::Vector2d p00 = nodes[size_t(i)].x, p11 = nodes[size_t(c11->second)].x;
    const Eigen::Vector2d p01 = nodes[size_t(c01->second)].x, p10 = nodes[size_t(c10->second)].x;
    Eigen::Vector2d ctr;
    if (!intersect(p00, (p11 - p00).normalized(), p01, (p10 - p01).normalized(), &ctr)) continue;
    const double size = std::min((p11 - p00).norm(), (p10 - p01).norm());
    const double rd = std::max(1.0, 0.4 * c.w);
    double dsum = 0, dn = 0;
    for (double dy = -rd; dy <= rd + 1e-9; dy += 0.5)
      for (double dx = -rd; dx <= rd + 1e-9; dx += 0.5)
        if (dx * dx + dy * dy <= rd * rd) {
          dsum += sample(c.g, ctr.x() + dx, ctr.y() + dy);
          dn += 1;
        }
    std::vector<double> bg;
    const double rb = std::max(2.5 * c.w, 0.2 * size);
    for (int k = 0; k < 24; ++k) {
      const double t = 2 * kPi * k / 24;
      bg.push_back(sample(c.g, ctr.x() + rb * std::cos(t), ctr.y() + rb * std::sin(t)));
    }
    cells.push_back({key.first, key.second, median(bg) - dsum / dn});
  }
  det.n_cells_seen = int(cells.size());
  if (int(cells.size()) < opt.min_cells) {
    det.reason = "too few complete cells to read the dot code (" + std::to_string(cells.size()) +
                 " < " + std::to_string(opt.min_cells) + ")";
    return det;
  }
  // Two classes of cell darkness (dot / no dot): split by 2-means, then leave the cells
  // near the split unknown.
  std::vector<double> dv;
  for (const Cell& cl : cells) dv.push_back(cl.dark);
  std::sort(dv.begin(), dv.end());
  double lo = dv.front(), hi = dv.back(), thr = 0.5 * (lo + hi);
  for (int it = 0; it < 30; ++it) {
    double s0 = 0, n0 = 0, s1s = 0, n1 = 0;
    for (double d : dv) (d < thr ? (s0 += d, n0 += 1) : (s1s += d, n1 += 1));
    if (n0 == 0 || n1 == 0) break;
    lo = s0 / n0;
    hi = s1s / n1;
    thr = 0.5 * (lo + hi);
  }
  const double gap = hi - lo;
  if (!(gap > 6 * c.sig_g)) {
    det.reason = "the dots cannot be told from empty cells (contrast gap " + std::to_string(gap) +
                 ", noise " + std::to_string(c.sig_g) + ")";
    return det;
  }
  std::vector<Cell> known;
  for (Cell& cl : cells) {
    if (std::abs(cl.dark - thr) < 0.2 * gap) continue;
    cl.bit = cl.dark > thr ? 1 : 0;
    known.push_back(cl);
  }
  if (int(known.size()) < opt.min_cells) {
    det.reason = "too few cells read with confidence (" + std::to_string(known.size()) + ")";
    return det;
  }
  // Every placement of the seen cells on the board's code: 8 symmetries x offsets.
  const int CR = board.code.rows, CC = board.code.cols;
  int best = 1 << 30, second = 1 << 30, best_s = -1;
  Eigen::Vector2i best_T(0, 0);
  for (int s = 0; s < 8; ++s) {
    const Eigen::Matrix2i A = symmetry_matrix(s);
    // Cell centre p = (gi + .5, gj + .5) -> board cell = A p - .5 + T; in doubled units.
    std::vector<Eigen::Vector2i> q;
    int rmin = 1 << 30, rmax = -(1 << 30), cmin = 1 << 30, cmax = -(1 << 30);
    for (const Cell& cl : known) {
      const Eigen::Vector2i p2(2 * cl.gi + 1, 2 * cl.gj + 1);
      const Eigen::Vector2i a2 = A * p2;  // odd
      const Eigen::Vector2i base((a2.x() - 1) / 2, (a2.y() - 1) / 2);
      q.push_back(base);
      rmin = std::min(rmin, base.x());
      rmax = std::max(rmax, base.x());
      cmin = std::min(cmin, base.y());
      cmax = std::max(cmax, base.y());
    }
    for (int tr = -rmin; tr + rmax < CR; ++tr)
      for (int tc = -cmin; tc + cmax < CC; ++tc) {
        int e = 0;
        for (size_t k = 0; k < known.size() && e < second; ++k)
          e += int(board.code.at(q[k].x() + tr, q[k].y() + tc)) != known[k].bit;
        if (e < best) {
          second = best;
          best = e;
          best_s = s;
          best_T = Eigen::Vector2i(tr, tc);
        } else if (e < second)
          second = e;
      }
  }
  det.code_errors = best;
  det.code_second_best = second;
  if (best_s < 0) {
    det.reason = "the seen cells span more than the board";
    return det;
  }
  // Accept only a placement that a handful of misread dots could not have produced from
  // another one: second >= 2 best + 2 (and a small error fraction).
  if (!(second >= 2 * best + 2) || best > int(0.05 * double(known.size()))) {
    det.reason = "dot code ambiguous: best placement " + std::to_string(best) +
                 " mismatches, next " + std::to_string(second) + " over " +
                 std::to_string(known.size()) + " cells";
    return det;
  }
  det.symmetry = best_s;
  // Labels: crossing (gi, gj) -> board (row, col) = A (gi, gj) + T, in the same units, since
  // the map sends cell centre p to A p + T = board cell + (.5, .5).
  const Eigen::Matrix2i A = symmetry_matrix(best_s);
  // base = (A p2 - 1) / 2 with p2 = 2g + 1 and board cell = base + T; board crossing = A g + T'.
  // For the cell (0,0) the board corner nearest A's image: derive T' from one cell exactly.
  const Eigen::Vector2i g0(known[0].gi, known[0].gj);
  const Eigen::Vector2i a2 = A * Eigen::Vector2i(2 * g0.x() + 1, 2 * g0.y() + 1);
  const Eigen::Vector2i cell0((a2.x() - 1) / 2 + best_T.x(), (a2.y() - 1) / 2 + best_T.y());
  // Board cell centre (cell0 + .5) = A (g0 + .5) + T'  =>  2 T' = 2 cell0 + 1 - A (2 g0 + 1).
  const Eigen::Vector2i Tp2 = Eigen::Vector2i(2 * cell0.x() + 1, 2 * cell0.y() + 1) - a2;
  const Eigen::Vector2i Tp(Tp2.x() / 2, Tp2.y() / 2);
  std::vector<cv::Point2f> src, dst;
  std::vector<int> idx;
  for (int i : comp) {
    const Node& n = nodes[size_t(i)];
    const Eigen::Vector2i rc = A * Eigen::Vector2i(n.gi, n.gj) + Tp;
    if (rc.x() < 0 || rc.y() < 0 || rc.x() >= board.grid.rows || rc.y() >= board.grid.cols)
      continue;
    const int id = board.id(rc.x(), rc.y());
    const Eigen::Vector3d X = board.points.at(id);
    DetectedPoint p;
    p.id = id;
    p.u = n.x.x();
    p.v = n.x.y();
    p.gi = n.gi;
    p.gj = n.gj;
    p.fit_rms_px = n.rms;
    det.points.push_back(p);
    src.emplace_back(float(X.x()), float(X.y()));
    dst.emplace_back(float(p.u), float(p.v));
  }
  if (opt.dewarp) {
    // Fit D(H(X)) to the labelled points, keep its inliers, undistort them; the homography
    // check below then runs on the undistorted points.
    std::vector<Eigen::Vector2d> bxy, im;
    for (const DetectedPoint& p : det.points) {
      const Eigen::Vector3d& X = board.points.at(p.id);
      bxy.emplace_back(X.x(), X.y());
      im.emplace_back(p.u, p.v);
    }
    det.dewarp = fit_dewarp(bxy, im, image.cols, image.rows, opt.dewarp_options);
    if (!det.dewarp.ok) {
      det.reason = det.dewarp.reason;
      det.points.clear();
      return det;
    }
    std::vector<DetectedPoint> kept;
    src.clear();
    dst.clear();
    for (size_t k = 0; k < det.points.size(); ++k) {
      if (!det.dewarp.inlier[k]) continue;
      DetectedPoint p = det.points[k];
      p.u = det.dewarp.undistorted[k].x();
      p.v = det.dewarp.undistorted[k].y();
      kept.push_back(p);
      src.emplace_back(float(bxy[k].x()), float(bxy[k].y()));
      dst.emplace_back(float(p.u), float(p.v));
    }
    det.points = kept;
  }
  // One homography must carry the board onto every labelled point (a planar board, no
  // distortion assumed, or dewarped above): points beyond max_homography_px are dropped.
  for (int pass = 0; pass < 3 && src.size() >= 4; ++pass) {
    const cv::Mat Hm = cv::findHomography(src, dst, 0);
    if (Hm.empty()) break;
    std::vector<cv::Point2f> proj;
    cv::perspectiveTransform(src, proj, Hm);
    std::vector<cv::Point2f> s2, d2;
    std::vector<DetectedPoint> p2;
    double ss = 0;
    for (size_t k = 0; k < src.size(); ++k) {
      const double e = std::hypot(proj[k].x - dst[k].x, proj[k].y - dst[k].y);
      if (e <= opt.max_homography_px) {
        s2.push_back(src[k]);
        d2.push_back(dst[k]);
        p2.push_back(det.points[k]);
        ss += e * e;
      }
    }
    det.homography_rms_px = s2.empty() ? 0 : std::sqrt(ss / double(s2.size()));
    const bool same = s2.size() == src.size();
    src = s2;
    dst = d2;
    det.points = p2;
    if (same) break;
  }
  if (int(det.points.size()) < opt.min_points) {
    det.reason = "too few labelled points (" + std::to_string(det.points.size()) + ")";
    det.points.clear();
    return det;
  }
  double rsum = 0;
  for (const DetectedPoint& p : det.points) rsum += p.fit_rms_px;
  det.local_fit_rms_px = rsum / double(det.points.size());
  det.coverage = double(det.points.size()) / double(board.points.size());
  det.ok = true;
  return det;
}

Dataset detect_dataset(const std::vector<std::string>& images, const Board& board,
                       const DetectOptions& opt) {
  return detect_dataset(images, board, opt, {}, nullptr, nullptr, nullptr);
}

Dataset detect_dataset(const std::vector<std::string>& images, const Board& board,
                       const DetectOptions& opt, const std::vector<DetectGeometry>& geometry,
                       void (*progress)(const std::string&, void*), void* user,
                       std::vector<ViewDetection>* detections) {
  opt.validate();
  Dataset d;
  d.dewarped = opt.dewarp;
  d.phantom = board.points;
  d.phantom_name = board.name;
  auto say = [&](const std::string& s) {
    if (progress) progress(s, user);
  };
  for (size_t i = 0; i < images.size(); ++i) {
    const std::string& path = images[i];
    ImageMeta meta;
    std::vector<cv::Mat> frames =
        read_image_frames(path, &meta);  // throws ImageError naming the file
    GeometryOverride ov;
    if (i < geometry.size()) {
      ov.alpha_deg = geometry[i].alpha_deg;
      ov.beta_deg = geometry[i].beta_deg;
      ov.sid_mm = geometry[i].sid_mm;
    }
    require_geometry(&meta, path, ov);
    if (d.width == 0) {
      d.width = meta.width;
      d.height = meta.height;
      d.device = meta.manufacturer.empty() ? "" : meta.manufacturer + " " + meta.model;
    } else if (d.width != meta.width || d.height != meta.height) {
      throw ImageError(path + ": image size " + std::to_string(meta.width) + "x" +
                       std::to_string(meta.height) + " differs from the first image's " +
                       std::to_string(d.width) + "x" + std::to_string(d.height) +
                       "; one dataset needs one detector size");
    }
    if (meta.has_spacing && d.pixel_spacing_mm == 0) d.pixel_spacing_mm = meta.pixel_spacing_mm;
    DetectOptions o = opt;
    if (opt.auto_polarity && meta.photometric == "MONOCHROME1") o.wires_dark = !opt.wires_dark;
    for (size_t fr = 0; fr < frames.size(); ++fr) {
      const std::string name = frames.size() > 1 ? path + " frame " + std::to_string(fr + 1) : path;
      ViewDetection det = detect_view(frames[fr], board, o);
      if (detections) detections->push_back(det);
      if (!det.ok) {
        const std::string msg = name + ": no usable board: " + det.reason;
        d.warnings.push_back(msg);
        say("[" + std::to_string(i + 1) + "/" + std::to_string(images.size()) + "] " + msg);
        continue;
      }
      DatasetView v;
      v.alpha_deg = meta.alpha_deg;
      v.beta_deg = meta.beta_deg;
      v.sid_mm = meta.sid_mm;
      v.image = path;
      for (const DetectedPoint& p : det.points) v.points.push_back({p.id, p.u, p.v});
      std::sort(v.points.begin(), v.points.end(),
                [](const ImagePoint& a, const ImagePoint& b) { return a.id < b.id; });
      d.views.push_back(v);
      char buf[256];
      std::snprintf(
          buf, sizeof buf,
          "[%zu/%zu] %s: %zu points, line-fit rms %.3f px, homography rms %.3f px, coverage %.0f%%",
          i + 1, images.size(), name.c_str(), det.points.size(), det.local_fit_rms_px,
          det.homography_rms_px, 100 * det.coverage);
      std::string line = buf;
      if (opt.dewarp) {
        const DewarpResult& w = det.dewarp;
        std::snprintf(buf, sizeof buf,
                      "; dewarp: homography rms %.3f -> %.3f px, k1 %.4f k2 %.4f s %.4f rad, "
                      "centre (%.1f, %.1f)",
                      w.rms_before_px, w.rms_after_px, w.distortion.k1, w.distortion.k2,
                      w.distortion.s, w.distortion.cx, w.distortion.cy);
        line += buf;
      }
      say(line);
    }
  }
  return d;
}

cv::Mat draw_detection(const cv::Mat& image, const ViewDetection& det) {
  cv::Mat g8, out;
  cv::normalize(image, g8, 0, 255, cv::NORM_MINMAX, CV_8U);
  cv::cvtColor(g8, out, cv::COLOR_GRAY2BGR);
  for (const DetectedPoint& p : det.points) {
    const cv::Point c(int(std::lround(p.u)), int(std::lround(p.v)));
    const cv::Scalar col = p.id >= 0 ? cv::Scalar(0, 200, 0) : cv::Scalar(0, 0, 255);
    cv::drawMarker(out, c, col, cv::MARKER_CROSS, 7, 1);
    if (p.id >= 0 && p.id % 5 == 0)
      cv::putText(out, std::to_string(p.id), c + cv::Point(3, -3), cv::FONT_HERSHEY_PLAIN, 0.7, col,
                  1);
  }
  if (!det.ok)
    cv::putText(out, det.reason, cv::Point(5, 15), cv::FONT_HERSHEY_PLAIN, 1.0,
                cv::Scalar(0, 0, 255), 1);
  return out;
}

}  // namespace carm::fit
