#include "detect/border.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>

namespace carm::fit::detail {

namespace {

double cross2(const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  return a.x() * b.y() - a.y() * b.x();
}

// Whether one wire of the board covers the segment from X to X + len * d (board mm).
bool wire_covers(const Board& b, const Eigen::Vector2d& X, const Eigen::Vector2d& d, double len) {
  const Eigen::Vector2d Y = X + len * d;
  for (const BoardWire& w : b.wires) {
    const Eigen::Vector2d ab = w.b - w.a;
    const double L = ab.norm();
    if (!(L > 0)) continue;
    const Eigen::Vector2d u = ab / L;
    if (std::abs(u.dot(d)) < 0.999) continue;
    const double tol = 0.25 * w.width_mm;
    if (std::abs(cross2(X - w.a, u)) > tol || std::abs(cross2(Y - w.a, u)) > tol) continue;
    const double s0 = (X - w.a).dot(u), s1 = (Y - w.a).dot(u);
    if (std::min(s0, s1) >= -tol && std::max(s0, s1) <= L + tol) return true;
  }
  return false;
}

// Homography from board offsets (grid steps: x = col, y = row) to image px by the DLT on
// normalised image coordinates; rms: its residual on the points, px.
bool local_homography(const std::vector<Eigen::Vector2d>& bx,
                      const std::vector<Eigen::Vector2d>& im, Eigen::Matrix3d* H, double* rms) {
  const size_t n = bx.size();
  Eigen::Vector2d m = Eigen::Vector2d::Zero();
  for (const Eigen::Vector2d& p : im) m += p;
  m /= double(n);
  double md = 0;
  for (const Eigen::Vector2d& p : im) md += (p - m).norm();
  md /= double(n);
  if (!(md > 0)) return false;
  const double s = std::sqrt(2.0) / md;
  Eigen::Matrix<double, 9, 9> N = Eigen::Matrix<double, 9, 9>::Zero();
  for (size_t k = 0; k < n; ++k) {
    const double X = bx[k].x(), Y = bx[k].y();
    const double x = s * (im[k].x() - m.x()), y = s * (im[k].y() - m.y());
    Eigen::Matrix<double, 9, 1> r1, r2;
    r1 << X, Y, 1, 0, 0, 0, -x * X, -x * Y, -x;
    r2 << 0, 0, 0, X, Y, 1, -y * X, -y * Y, -y;
    N += r1 * r1.transpose() + r2 * r2.transpose();
  }
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 9, 9>> es(N);
  const auto& ev = es.eigenvalues();
  // A second near-null direction: the points do not fix a homography.
  if (!(ev(1) > 1e-9 * ev(8))) return false;
  const Eigen::Matrix<double, 9, 1> h = es.eigenvectors().col(0);
  Eigen::Matrix3d Hn;
  Hn << h(0), h(1), h(2), h(3), h(4), h(5), h(6), h(7), h(8);
  Eigen::Matrix3d Tinv = Eigen::Matrix3d::Identity();
  Tinv(0, 0) = Tinv(1, 1) = 1 / s;
  Tinv(0, 2) = m.x();
  Tinv(1, 2) = m.y();
  *H = Tinv * Hn;
  double ss = 0;
  for (size_t k = 0; k < n; ++k) {
    const Eigen::Vector3d q = *H * Eigen::Vector3d(bx[k].x(), bx[k].y(), 1);
    if (!(std::abs(q.z()) > 1e-12)) return false;
    ss += (q.head<2>() / q.z() - im[k]).squaredNorm();
  }
  *rms = std::sqrt(ss / double(n));
  return true;
}

Eigen::Vector2d apply(const Eigen::Matrix3d& H, double x, double y) {
  const Eigen::Vector3d q = H * Eigen::Vector3d(x, y, 1);
  return q.head<2>() / q.z();
}

// Median darkness of the fitted wire through x along +-e from r1 to r2 (one side).
double arm_depth(const WireImage& c, const Eigen::Vector2d& x, const Eigen::Vector2d& e,
                 double base, double r1, double r2) {
  std::vector<double> d;
  for (double t = r1; t <= r2; t += 1.0) {
    const Eigen::Vector2d q = x + t * e;
    if (q.x() < 1 || q.y() < 1 || q.x() > c.g.cols - 2 || q.y() > c.g.rows - 2) continue;
    d.push_back(base - sample(c.g, q.x(), q.y()));
  }
  return d.size() < 4 ? 0 : median(d);
}

}  // namespace

std::vector<DetectedPoint> recover_points(const WireImage& c, const Board& board,
                                          const std::vector<DetectedPoint>& labelled,
                                          const Eigen::Matrix2i& A, const Eigen::Vector2i& T,
                                          const RecoverOptions& opt) {
  std::vector<DetectedPoint> out;
  const int R = board.grid.rows, C = board.grid.cols;
  const double pitch = board.grid.pitch_mm;
  if (labelled.size() < 6) return out;
  // Known image positions by board (row, col); NaN = not labelled.
  const double nan = std::nan("");
  std::vector<Eigen::Vector2d> at(size_t(R) * C, Eigen::Vector2d(nan, nan));
  std::vector<int> tried(size_t(R) * C, 0);  // neighbours it was last tried with
  std::vector<double> rmsv;
  for (const DetectedPoint& p : labelled) {
    const int k = p.id - board.grid.first_id;
    if (k < 0 || k >= R * C) continue;
    at[size_t(k)] = Eigen::Vector2d(p.u, p.v);
    rmsv.push_back(p.fit_rms_px);
  }
  const double max_rms = std::max(opt.min_rms_px, opt.max_rms_factor * median(rmsv));
  const double tol = std::max(opt.max_shift_px, 0.3 * c.w);
  const double need = c.min_contrast_sigma * c.sig_g;
  const double h = std::max(3.0, 1.5 * c.w);
  const Eigen::Matrix2i Ainv = A.transpose();  // A is a signed permutation
  const int W = opt.window;
  // Lines are fitted on the background-flattened image: in g the board's substrate edge,
  // a few px outside the outer wires, is a step that pulls their centroids outwards
  // (0.1 - 0.3 px measured at 30 degrees); the flattening (flatten.hpp) takes it out.
  WireImage cf = c;
  if (!c.flat.empty()) cf.g = c.flat;
  for (int pass = 0; pass < opt.passes; ++pass) {
    std::vector<std::pair<int, Eigen::Vector2d>> found;
    std::vector<Eigen::Vector2d> bx, im;
    for (int r = 0; r < R; ++r) {
      for (int col = 0; col < C; ++col) {
        const size_t k = size_t(r) * C + col;
        if (!std::isnan(at[k].x())) continue;
        bx.clear();
        im.clear();
        int row_seen = 0, col_seen = 0;
        for (int dr = -W; dr <= W; ++dr) {
          bool any = false;
          for (int dc = -W; dc <= W; ++dc) {
            const int rr = r + dr, cc = col + dc;
            if (rr < 0 || cc < 0 || rr >= R || cc >= C) continue;
            const Eigen::Vector2d& q = at[size_t(rr) * C + cc];
            if (std::isnan(q.x())) continue;
            bx.emplace_back(dc, dr);
            im.push_back(q);
            any = true;
          }
          row_seen += any;
        }
        for (int dc = -W; dc <= W; ++dc)
          for (const Eigen::Vector2d& b : bx)
            if (int(b.x()) == dc) {
              ++col_seen;
              break;
            }
        const int nb = int(bx.size());
        if (nb < opt.min_neighbours || row_seen < 2 || col_seen < 2 || nb <= tried[k]) continue;
        tried[k] = nb;
        Eigen::Matrix3d H;
        double hrms = 0;
        if (!local_homography(bx, im, &H, &hrms) || hrms > opt.max_local_h_px) continue;
        const Eigen::Vector2d pred = apply(H, 0, 0);
        if (!(pred.allFinite())) continue;
        // Arms: board +X, -X (wire 0, along the row) and +Y, -Y (wire 1, along the column).
        const Eigen::Vector2d X = board.crossing(r, col);
        bool arm[2][2];  // [wire][0: plus, 1: minus]
        double reach[2] = {1e30, 1e30};
        Eigen::Vector2d e[2];
        for (int i = 0; i < 2; ++i) {
          const Eigen::Vector2d d = i == 0 ? Eigen::Vector2d(1, 0) : Eigen::Vector2d(0, 1);
          for (int sgn = 0; sgn < 2; ++sgn) {
            const double s = sgn == 0 ? 1 : -1;
            arm[i][sgn] = wire_covers(board, X, s * d, 0.75 * pitch);
            if (arm[i][sgn])
              reach[i] = std::min(reach[i], (apply(H, s * d.x(), s * d.y()) - pred).norm());
          }
          e[i] = (apply(H, 0.1 * d.x(), 0.1 * d.y()) - apply(H, -0.1 * d.x(), -0.1 * d.y()))
                     .normalized();
        }
        if (!(arm[0][0] || arm[0][1]) || !(arm[1][0] || arm[1][1])) continue;
        const double sin_ang = std::abs(cross2(e[0], e[1]));
        // A collapsed homography (NaN directions, no spacing) predicts nothing.
        if (!e[0].allFinite() || !e[1].allFinite() || !(sin_ang >= 0.3) ||
            !(std::min(reach[0], reach[1]) > 2 * h))
          continue;
        const double r1 = (h + c.w) / sin_ang + 1.0;
        const double m = 0.7 * std::min(reach[0], reach[1]) + h + 2;
        if (pred.x() < m || pred.y() < m || pred.x() > c.g.cols - 1 - m ||
            pred.y() > c.g.rows - 1 - m)
          continue;
        // Background: a ring 1.5 times the ring test's, only inside the board's cells at this
        // point (quadrants bounded by two arms), away from the wires.
        const double rb = 1.5 * std::max(5.0, 2.5 * c.w);  // wider: a corner has one cell
        std::vector<double> bg;
        for (int s = 0; s < 72; ++s) {
          const double t = 2 * kPi * s / 72;
          const Eigen::Vector2d v(std::cos(t), std::sin(t));
          const double a0 = cross2(v, e[1]) / cross2(e[0], e[1]);  // v = a0 e0 + a1 e1
          const double a1 = cross2(e[0], v) / cross2(e[0], e[1]);
          if (!arm[0][a0 > 0 ? 0 : 1] || !arm[1][a1 > 0 ? 0 : 1]) continue;
          const double clear = 0.5 * c.w + 2;  // off the blurred wires
          if (std::abs(cross2(e[0], v)) * rb < clear || std::abs(cross2(e[1], v)) * rb < clear)
            continue;
          bg.push_back(sample(cf.g, pred.x() + rb * v.x(), pred.y() + rb * v.y()));
        }
        if (bg.size() < 4) continue;
        Node n;
        n.x = pred;
        n.e[0] = e[0];
        n.e[1] = e[1];
        n.base = median(bg);
        // Each wire is fitted on a node of its own: a wire that passes is fitted here on
        // both sides; a wire that ends here is fitted centred on the next crossing along it
        // when that one is known (both of its sides: a long, well-conditioned line), else
        // on its one side here. Arms reach as far as refine()'s, or to r1 short of the
        // neighbouring crossings if that is farther.
        Node wn[2] = {n, n};
        int sides[2];
        double r2[2];
        bool ok = true, moves[2];
        for (int i = 0; i < 2; ++i) {
          sides[i] = arm[i][0] && arm[i][1] ? 0 : (arm[i][0] ? 1 : -1);
          r2[i] = std::max(0.7 * reach[i], reach[i] - r1);  // as refine(), or longer
          moves[i] = true;
          if (sides[i] != 0) {
            const int rr = r + (i == 1 ? sides[i] : 0), cc = col + (i == 0 ? sides[i] : 0);
            const Eigen::Vector2d& q = at[size_t(rr) * C + cc];
            if (!std::isnan(q.x())) {
              wn[i].x = q;
              // Direction at the neighbour, still pointing along board +X (+Y).
              const Eigen::Vector2d u = i == 0 ? Eigen::Vector2d(1, 0) : Eigen::Vector2d(0, 1);
              const Eigen::Vector2d o = sides[i] * u;
              wn[i].e[i] = (apply(H, o.x() + 0.1 * u.x(), o.y() + 0.1 * u.y()) -
                            apply(H, o.x() - 0.1 * u.x(), o.y() - 0.1 * u.y()))
                               .normalized();
              sides[i] = 0;
              moves[i] = false;
            }
          }
          if (r2[i] < r1 + 3) ok = false;  // fit_wire needs 6 profiles
        }
        double rms[2] = {0, 0}, ps[2];
        for (int it = 0; it < 2 && ok; ++it) {
          Eigen::Vector2d p[2], d[2];
          for (int i = 0; i < 2 && ok; ++i)
            ok = fit_wire(cf, wn[i], i, r1, r2[i], &p[i], &d[i], &rms[i], &ps[i], sides[i]);
          Eigen::Vector2d x;
          if (!ok || !intersect(p[0], d[0], p[1], d[1], &x) || (x - pred).norm() > tol) {
            ok = false;
            break;
          }
          n.x = x;
          n.e[0] = d[0];
          n.e[1] = d[1];
          for (int i = 0; i < 2; ++i) {
            wn[i].e[i] = d[i];
            if (moves[i]) wn[i].x = x;
          }
        }
        if (!ok) continue;
        if (rms[0] > max_rms || rms[1] > max_rms) continue;
        // Every arm the board has must be a wire here: dark, and of one darkness.
        double dmin = 1e30, dmax = 0;
        for (int i = 0; i < 2; ++i)
          for (int sgn = 0; sgn < 2; ++sgn) {
            if (!arm[i][sgn]) continue;
            const double dep = arm_depth(cf, n.x, (sgn == 0 ? 1.0 : -1.0) * n.e[i], n.base, r1,
                                         std::min(r2[i], 0.7 * reach[i]));
            dmin = std::min(dmin, dep);
            dmax = std::max(dmax, dep);
          }
        if (dmin < need || dmin < 0.5 * dmax) continue;
        // The background around it must be flat against the wire's darkness (not a
        // shutter edge or a clutter step).
        std::sort(bg.begin(), bg.end());
        const double spread = bg[bg.size() * 85 / 100] - bg[bg.size() * 15 / 100];
        if (spread > 0.5 * dmin + 2 * c.sig_g) continue;
        found.emplace_back(int(k), n.x);
        DetectedPoint q;
        q.id = board.id(r, col);
        q.u = n.x.x();
        q.v = n.x.y();
        const Eigen::Vector2i g = Ainv * (Eigen::Vector2i(r, col) - T);
        q.gi = g.x();
        q.gj = g.y();
        q.fit_rms_px = std::sqrt(0.5 * (rms[0] * rms[0] + rms[1] * rms[1]));
        out.push_back(q);
      }
    }
    if (found.empty()) break;
    for (const auto& [k, x] : found) at[size_t(k)] = x;
  }
  return out;
}

}  // namespace carm::fit::detail
