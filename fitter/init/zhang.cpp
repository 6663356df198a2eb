#include "init/zhang.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <opencv2/calib3d.hpp>
#include <stdexcept>

namespace carm::fit::detail {

namespace {
using Vec2 = Eigen::Vector2d;
using Mat6 = Eigen::Matrix<double, 6, 6>;
using Vec6 = Eigen::Matrix<double, 6, 1>;
using Mat36 = Eigen::Matrix<double, 3, 6>;

// Hartley-normalised DLT homography, board (X, Y) -> image.
Mat3 homography(const std::vector<Vec3>& X, const std::vector<Vec2>& x) {
  const std::size_t n = X.size();
  Vec2 cX = Vec2::Zero(), cx = Vec2::Zero();
  for (std::size_t i = 0; i < n; ++i) {
    cX += X[i].head<2>();
    cx += x[i];
  }
  cX /= double(n);
  cx /= double(n);
  double sX = 0, sx = 0;
  for (std::size_t i = 0; i < n; ++i) {
    sX += (X[i].head<2>() - cX).norm();
    sx += (x[i] - cx).norm();
  }
  sX = std::sqrt(2.0) * double(n) / sX;
  sx = std::sqrt(2.0) * double(n) / sx;
  Eigen::Matrix<double, 9, 9> AtA = Eigen::Matrix<double, 9, 9>::Zero();
  for (std::size_t i = 0; i < n; ++i) {
    const Vec2 P = sX * (X[i].head<2>() - cX), p = sx * (x[i] - cx);
    Eigen::Matrix<double, 9, 1> r1, r2;
    r1 << P.x(), P.y(), 1, 0, 0, 0, -p.x() * P.x(), -p.x() * P.y(), -p.x();
    r2 << 0, 0, 0, P.x(), P.y(), 1, -p.y() * P.x(), -p.y() * P.y(), -p.y();
    AtA.noalias() += r1 * r1.transpose() + r2 * r2.transpose();
  }
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 9, 9>> es(AtA);
  const Eigen::Matrix<double, 9, 1> h = es.eigenvectors().col(0);
  Mat3 Hn;
  Hn << h(0), h(1), h(2), h(3), h(4), h(5), h(6), h(7), h(8);
  Mat3 TX, Tx_inv;
  TX << sX, 0, -sX * cX.x(), 0, sX, -sX * cX.y(), 0, 0, 1;
  Tx_inv << 1 / sx, 0, cx.x(), 0, 1 / sx, cx.y(), 0, 0, 1;
  return Tx_inv * Hn * TX;
}

struct Params {
  double f = 0, u0 = 0, v0 = 0;
  std::vector<Mat3> R;
  std::vector<Vec3> t;
};

double cost_of(const ZhangViews& v, const Params& p, std::size_t* n_out) {
  double ss = 0;
  std::size_t n = 0;
  for (std::size_t j = 0; j < v.X.size(); ++j)
    for (std::size_t i = 0; i < v.X[j].size(); ++i) {
      const Vec3 Xc = p.R[j] * v.X[j][i] + p.t[j];
      const double iz = 1.0 / Xc.z();
      const double du = p.f * Xc.x() * iz + p.u0 - v.x[j][i].x();
      const double dv = p.f * Xc.y() * iz + p.v0 - v.x[j][i].y();
      ss += du * du + dv * dv;
      ++n;
    }
  if (n_out) *n_out = n;
  return ss;
}
double residual_norm(const ZhangViews& v, const Params& p, std::size_t j, std::size_t i) {
  const Vec3 Xc = p.R[j] * v.X[j][i] + p.t[j];
  return std::hypot(p.f * Xc.x() / Xc.z() + p.u0 - v.x[j][i].x(),
                    p.f * Xc.y() / Xc.z() + p.v0 - v.x[j][i].y());
}

// Levenberg-Marquardt (Marquardt's diagonal scaling) from p. Parameters: c = (f, u0, v0), and
// per view a left rotation increment w (R <- exp(w) R) and t. Returns the final cost.
double run_lm(const ZhangViews& v, const ZhangOptions& opt, Params& p, int* iterations) {
  const std::size_t nv = v.X.size();
  double cost = cost_of(v, p, nullptr);
  double lambda = 1e-3;
  std::vector<Mat6> V(nv);
  std::vector<Mat36> W(nv);
  std::vector<Vec6> gv(nv);
  for (int it = 0; it < opt.max_iterations; ++it) {
    Mat3 U = Mat3::Zero();
    Vec3 gc = Vec3::Zero();
    for (std::size_t j = 0; j < nv; ++j) {
      V[j].setZero();
      W[j].setZero();
      gv[j].setZero();
      for (std::size_t i = 0; i < v.X[j].size(); ++i) {
        const Vec3 RX = p.R[j] * v.X[j][i];
        const Vec3 Xc = RX + p.t[j];
        const double iz = 1.0 / Xc.z(), xn = Xc.x() * iz, yn = Xc.y() * iz;
        const double ru = p.f * xn + p.u0 - v.x[j][i].x();
        const double rv = p.f * yn + p.v0 - v.x[j][i].y();
        // d(u, v)/dXc, then dXc/dw = -[RX]x, dXc/dt = I.
        Eigen::Matrix<double, 2, 3> dp;
        dp << p.f * iz, 0, -p.f * xn * iz, 0, p.f * iz, -p.f * yn * iz;
        Eigen::Matrix<double, 2, 6> Jv;
        Jv.leftCols<3>() = -dp * skew(RX);
        Jv.rightCols<3>() = dp;
        Eigen::Matrix<double, 2, 3> Jc;
        Jc << xn, 1, 0, yn, 0, 1;
        const Eigen::Vector2d r(ru, rv);
        U.noalias() += Jc.transpose() * Jc;
        gc.noalias() -= Jc.transpose() * r;
        V[j].noalias() += Jv.transpose() * Jv;
        W[j].noalias() += Jc.transpose() * Jv;
        gv[j].noalias() -= Jv.transpose() * r;
      }
    }
    bool accepted = false;
    for (int tries = 0; tries < 10 && !accepted; ++tries) {
      Mat3 S = U + lambda * Mat3(U.diagonal().asDiagonal());
      Vec3 rhs = gc;
      std::vector<Eigen::LDLT<Mat6>> Vinv(nv);
      for (std::size_t j = 0; j < nv; ++j) {
        Vinv[j].compute(V[j] + lambda * Mat6(V[j].diagonal().asDiagonal()));
        const Mat36 WVi = Vinv[j].solve(W[j].transpose()).transpose();
        S.noalias() -= WVi * W[j].transpose();
        rhs.noalias() -= WVi * gv[j];
      }
      const Vec3 dc = S.ldlt().solve(rhs);
      Params q = p;
      q.f += dc(0);
      q.u0 += dc(1);
      q.v0 += dc(2);
      for (std::size_t j = 0; j < nv; ++j) {
        const Vec6 dj = Vinv[j].solve(gv[j] - W[j].transpose() * dc);
        q.R[j] = exp_so3(dj.head<3>()) * p.R[j];
        q.t[j] += dj.tail<3>();
      }
      const double qc = cost_of(v, q, nullptr);
      if (std::isfinite(qc) && qc < cost) {
        const double drop = (cost - qc) / cost;
        p = std::move(q);
        cost = qc;
        lambda = std::max(lambda * 0.1, 1e-12);
        accepted = true;
        *iterations = it + 1;
        if (drop < opt.rel_tol) it = opt.max_iterations;  // converged
      } else {
        lambda *= 10.0;
      }
    }
    if (!accepted) break;  // no step lowers the cost: at the minimum to machine precision
  }
  return cost;
}
}  // namespace

ZhangResult zhang_constant_intrinsics(const ZhangViews& v, const ZhangOptions& opt) {
  const std::size_t nv = v.X.size();
  const double cu = 0.5 * (v.width - 1.0), cv = 0.5 * (v.height - 1.0);
  Params p;
  p.u0 = cu;
  p.v0 = cv;
  p.R.resize(nv);
  p.t.resize(nv);

  if (opt.planar_z0) {
    // Closed-form f with the principal point at the image centre (as OpenCV starts):
    // with H' = T^-1 H and x = 1/f^2, h1'^T diag(x, x, 1) h2' = 0 and
    // h1'^T D h1' = h2'^T D h2' are linear in x.
    std::vector<Mat3> Hs(nv);
    double num = 0, den = 0;
    Mat3 Tinv;
    Tinv << 1, 0, -cu, 0, 1, -cv, 0, 0, 1;
    for (std::size_t j = 0; j < nv; ++j) {
      Hs[j] = homography(v.X[j], v.x[j]);
      Mat3 H = Tinv * Hs[j];
      H /= H.col(0).norm();  // the scale of H is free; equalise the rows of the system
      const Vec3 h1 = H.col(0), h2 = H.col(1);
      const double a1 = h1.x() * h2.x() + h1.y() * h2.y(), b1 = h1.z() * h2.z();
      const double a2 = h1.head<2>().squaredNorm() - h2.head<2>().squaredNorm();
      const double b2 = h1.z() * h1.z() - h2.z() * h2.z();
      num += -(a1 * b1 + a2 * b2);
      den += a1 * a1 + a2 * a2;
    }
    const double x = num / den;
    if (x > 0) {
      p.f = 1.0 / std::sqrt(x);
    } else if (opt.f_guess_px > 0) {
      p.f = opt.f_guess_px;  // near-frontal views: no closed form, start from the guess
    } else {
      throw std::runtime_error(
          "the homographies give no real focal length (the views may all face the board "
          "head-on; Zhang's method needs tilted views, or a pixel spacing for a guess)");
    }
    const Mat3 Kinv = (Mat3() << 1 / p.f, 0, -cu / p.f, 0, 1 / p.f, -cv / p.f, 0, 0, 1).finished();
    for (std::size_t j = 0; j < nv; ++j) {
      const Mat3 M = Kinv * Hs[j];
      double lam = 2.0 / (M.col(0).norm() + M.col(1).norm());
      if (M(2, 2) * lam < 0) lam = -lam;  // the board is in front of the source
      Mat3 Rm;
      Rm.col(0) = lam * M.col(0);
      Rm.col(1) = lam * M.col(1);
      Rm.col(2) = Rm.col(0).cross(Rm.col(1));
      p.R[j] = nearest_rotation(Rm);
      p.t[j] = lam * M.col(2);
    }
  } else {
    if (!(opt.f_guess_px > 0)) throw std::runtime_error("a non-planar phantom needs a focal guess");
    p.f = opt.f_guess_px;
    const cv::Matx33d K(p.f, 0, cu, 0, p.f, cv, 0, 0, 1);
    for (std::size_t j = 0; j < nv; ++j) {
      std::vector<cv::Point3d> obj;
      std::vector<cv::Point2d> img;
      for (std::size_t i = 0; i < v.X[j].size(); ++i) {
        obj.emplace_back(v.X[j][i].x(), v.X[j][i].y(), v.X[j][i].z());
        img.emplace_back(v.x[j][i].x(), v.x[j][i].y());
      }
      cv::Vec3d rvec, tvec;
      if (!cv::solvePnP(obj, img, K, cv::noArray(), rvec, tvec, false, cv::SOLVEPNP_ITERATIVE))
        throw std::runtime_error("solvePnP found no pose for view " + std::to_string(j));
      p.R[j] = exp_so3(Vec3(rvec[0], rvec[1], rvec[2]));
      p.t[j] = Vec3(tvec[0], tvec[1], tvec[2]);
    }
  }

  std::size_t n = 0;
  ZhangResult out;
  out.start_rms_px = std::sqrt(cost_of(v, p, &n) / double(n));
  double cost = run_lm(v, opt, p, &out.iterations);

  // Gross outliers (mislabelled points) would bias everything downstream: drop the points
  // beyond reject_sigmas robust sigmas (1.4826 MAD of the residual norms, at least 1 px)
  // and solve again from where the first solve stopped.
  if (opt.reject_sigmas > 0) {
    std::vector<double> norms;
    norms.reserve(n);
    for (std::size_t j = 0; j < nv; ++j)
      for (std::size_t i = 0; i < v.X[j].size(); ++i) norms.push_back(residual_norm(v, p, j, i));
    std::vector<double> sorted = norms;
    std::nth_element(sorted.begin(), sorted.begin() + sorted.size() / 2, sorted.end());
    const double sigma = 1.4826 * sorted[sorted.size() / 2];
    const double limit = std::max(opt.reject_sigmas * sigma, 1.0);
    ZhangViews kept;
    kept.width = v.width;
    kept.height = v.height;
    std::size_t k = 0, rejected = 0;
    for (std::size_t j = 0; j < nv; ++j) {
      kept.X.emplace_back();
      kept.x.emplace_back();
      for (std::size_t i = 0; i < v.X[j].size(); ++i, ++k) {
        if (norms[k] > limit) {
          ++rejected;
          continue;
        }
        kept.X.back().push_back(v.X[j][i]);
        kept.x.back().push_back(v.x[j][i]);
      }
      if (kept.X.back().size() < 4)
        throw std::runtime_error("view " + std::to_string(j) +
                                 " keeps fewer than 4 points after outlier rejection");
    }
    if (rejected > 0) {
      int more = 0;
      cost = run_lm(kept, opt, p, &more);
      out.iterations += more;
      n -= rejected;
      out.rejected = int(rejected);
    }
  }
  out.f = p.f;
  out.u0 = p.u0;
  out.v0 = p.v0;
  out.R = std::move(p.R);
  out.t = std::move(p.t);
  out.rms_px = std::sqrt(cost / double(n));
  return out;
}

}  // namespace carm::fit::detail
