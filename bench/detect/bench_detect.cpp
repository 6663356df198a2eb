// Detection speed against cv::findChessboardCorners on a chessboard image of the same size,
// in the same run, and detection accuracy against the renderer's truth over views of the
// paper's grid. Also the renderer's speed.
//   carm_bench_detect [--views N] [--reps N] [--clutter A [--no-bars]] [--collimate F]
// --clutter and --collimate render the accuracy views (and the timed one) with
// carm-xray-sim's options of the same names; each view draws its own clutter.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>
#include <string>
#include <vector>

#include "board/board.hpp"
#include "detect/detect.hpp"
#include "sim/sim.hpp"
#include "xray_sim/xray_sim.hpp"

using namespace carm::fit;
using Clock = std::chrono::steady_clock;

namespace {

double ms_since(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

// A blurred, noisy 1024x1024 chessboard of 9 x 6 inner corners under a mild perspective.
cv::Mat chessboard_image(int W) {
  cv::Mat flat(700, 1000, CV_8U, cv::Scalar(255));
  const int sq = 100;
  for (int r = 0; r < 7; ++r)
    for (int c = 0; c < 10; ++c)
      if ((r + c) % 2 == 0)
        cv::rectangle(flat, cv::Rect(c * sq, r * sq, sq, sq), cv::Scalar(0), cv::FILLED);
  cv::Mat padded(900, 1200, CV_8U, cv::Scalar(255));
  flat.copyTo(padded(cv::Rect(100, 100, 1000, 700)));
  std::vector<cv::Point2f> s = {{0, 0}, {1200, 0}, {1200, 900}, {0, 900}};
  std::vector<cv::Point2f> d = {{80, 150}, {950, 60}, {990, 900}, {40, 820}};
  cv::Mat out;
  cv::warpPerspective(padded, out, cv::getPerspectiveTransform(s, d), cv::Size(W, W),
                      cv::INTER_LINEAR, cv::BORDER_CONSTANT, cv::Scalar(255));
  cv::GaussianBlur(out, out, cv::Size(0, 0), 1.0);
  cv::Mat noise(out.size(), CV_16S);
  cv::randn(noise, 0, 4);
  cv::Mat o16;
  out.convertTo(o16, CV_16S);
  o16 += noise;
  o16.convertTo(out, CV_8U);
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  int reps = 5, views = 12;
  XrayOptions xo;  // defaults: supersample 3, 20000 quanta, blur 0.4 + 0.5 px, 14 bit
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    const bool has_value = i + 1 < argc;
    if (a == "--reps" && has_value)
      reps = std::atoi(argv[++i]);
    else if (a == "--views" && has_value)
      views = std::atoi(argv[++i]);
    else if (a == "--clutter" && has_value)
      xo.clutter = std::atof(argv[++i]);
    else if (a == "--collimate" && has_value)
      xo.collimate = std::atof(argv[++i]);
    else if (a == "--no-bars")
      xo.clutter_bars = false;
    else {
      std::fprintf(stderr,
                   "usage: carm_bench_detect [--views N] [--reps N] [--clutter A [--no-bars]] "
                   "[--collimate F]\n");
      return 2;
    }
  }
  xo.validate();
  const Board b = default_board();
  const SimCarm carm = default_carm();
  // Accuracy over an even subset of the paper's 56 orientations.
  const std::vector<Orientation> grid = paper_grid();
  std::vector<double> render_ms, render_cpu, detect_ms, du_all, dv_all;
  int wrong = 0, off = 0, refused = 0, found = 0, visible = 0;
  const int step = std::max(1, int(grid.size()) / std::max(1, views));
  cv::Mat first;
  for (size_t k = 0; k < grid.size(); k += size_t(step)) {
    const Mat34 P = carm.P(grid[k].alpha_deg, grid[k].beta_deg, 1000);
    xo.seed = 100 + k;
    auto t0 = Clock::now();
    const std::clock_t rc0 = std::clock();
    const cv::Mat img = render_xray(b, P, xo);
    render_ms.push_back(ms_since(t0));
    render_cpu.push_back(1000.0 * double(std::clock() - rc0) / CLOCKS_PER_SEC);
    if (first.empty()) first = img;
    t0 = Clock::now();
    const ViewDetection d = detect_view(img, b, DetectOptions());
    detect_ms.push_back(ms_since(t0));
    for (const auto& [id, X] : b.points) {
      Eigen::Vector2d uv;
      if (project(P, X, &uv) && uv.x() >= 0 && uv.y() >= 0 && uv.x() <= 1023 && uv.y() <= 1023 &&
          in_open_field(xo, uv.x(), uv.y(), 0.0))
        ++visible;
    }
    if (!d.ok) {
      ++refused;
      std::printf("view alpha %g beta %g refused: %s\n", grid[k].alpha_deg, grid[k].beta_deg,
                  d.reason.c_str());
      continue;
    }
    for (const DetectedPoint& p : d.points) {
      Eigen::Vector2d uv;
      project(P, b.points.at(p.id), &uv);
      const double du = p.u - uv.x(), dv = p.v - uv.y();
      if (std::hypot(du, dv) > 2.0) {  // another crossing's id
        ++wrong;
        continue;
      }
      if (std::hypot(du, dv) > 0.5) ++off;
      du_all.push_back(du);
      dv_all.push_back(dv);
      ++found;
    }
  }
  double su = 0, sv = 0, ss = 0, mx = 0;
  for (size_t i = 0; i < du_all.size(); ++i) {
    su += du_all[i];
    sv += dv_all[i];
    const double e2 = du_all[i] * du_all[i] + dv_all[i] * dv_all[i];
    ss += e2;
    mx = std::max(mx, std::sqrt(e2));
  }
  const double n = double(std::max<size_t>(1, du_all.size()));
  std::printf("accuracy over %zu views (default C-arm, SID 1000, 20000 quanta, supersample 3",
              render_ms.size());
  if (xo.clutter > 0)
    std::printf(", clutter %g%s", xo.clutter, xo.clutter_bars ? " with bars" : "");
  if (xo.collimate > 0) std::printf(", collimate %g", xo.collimate);
  std::printf("):\n");
  std::printf("  points %d of %d visible crossings (%.1f%%), wrong labels %d, views refused %d\n",
              found, visible, 100.0 * found / std::max(1, visible), wrong, refused);
  std::printf("  points more than 0.5 px off (right id) %d\n", off);
  std::printf("  bias u %+.4f px, v %+.4f px; rms %.4f px; max %.3f px\n", su / n, sv / n,
              std::sqrt(ss / n), mx);
  // Speed: the same X-ray image repeatedly vs cv::findChessboardCorners + cornerSubPix.
  const cv::Mat chess = chessboard_image(1024);
  std::vector<double> td, tc, tdc, tcc, tnc;
  size_t chess_corners = 0;
  for (int r = 0; r < reps; ++r) {
    auto t0 = Clock::now();
    const std::clock_t c0 = std::clock();
    const ViewDetection d = detect_view(first, b, DetectOptions());
    tdc.push_back(1000.0 * double(std::clock() - c0) / CLOCKS_PER_SEC);
    td.push_back(ms_since(t0));
    t0 = Clock::now();
    const std::clock_t cc0 = std::clock();
    std::vector<cv::Point2f> corners;
    const bool ok =
        cv::findChessboardCorners(chess, cv::Size(9, 6), corners,
                                  cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE);
    if (ok)
      cv::cornerSubPix(chess, corners, cv::Size(5, 5), cv::Size(-1, -1),
                       cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 30, 0.01));
    tc.push_back(ms_since(t0));
    tcc.push_back(1000.0 * double(std::clock() - cc0) / CLOCKS_PER_SEC);
    chess_corners = ok ? corners.size() : 0;
    (void)d;
    // An image without a board: the search tries every width and polarity before refusing.
    const std::clock_t n0 = std::clock();
    const ViewDetection none = detect_view(chess, b, DetectOptions());
    tnc.push_back(1000.0 * double(std::clock() - n0) / CLOCKS_PER_SEC);
    if (none.ok) std::printf("the chessboard image was labelled as a wire board\n");
  }
  std::printf("speed on 1024x1024 (median of %d):\n", reps);
  std::printf("  detect_view %.1f ms wall, %.1f ms CPU (%d crossings labelled)\n", median(td),
              median(tdc), int(detect_view(first, b, DetectOptions()).points.size()));
  std::printf("  detect_view on an image without a board (the chessboard): %.1f ms CPU\n",
              median(tnc));
  std::printf("  findChessboardCorners+cornerSubPix %.1f ms wall, %.1f ms CPU (%zu corners)\n",
              median(tc), median(tcc), chess_corners);
  std::printf("  ratio detect_view / findChessboardCorners = %.2f (wall), %.2f (CPU)\n",
              median(td) / median(tc), median(tdc) / median(tcc));
  std::printf(
      "  render_xray %.0f ms wall, %.0f ms CPU per image (median over the accuracy views)\n",
      median(render_ms), median(render_cpu));
  return 0;
}
