#include "detect/detect.hpp"

#include "detect/dewarp_points.hpp"

#include <algorithm>
#include <atomic>
#include <condition_variable>
#include <cmath>
#include <cstdio>
#include <exception>
#include <mutex>
#include <optional>
#include <thread>
#include <opencv2/calib3d.hpp>
#include <opencv2/core/utility.hpp>
#include <opencv2/imgproc.hpp>

#include "detect/border.hpp"
#include "detect/code.hpp"
#include "detect/crossings.hpp"
#include "detect/flatten.hpp"
#include "detect/grid.hpp"
#include "detect/search.hpp"
#include "detect/volume_view.hpp"
#include "imageio/imageio.hpp"

namespace carm::fit {

void DetectOptions::validate() const {
  auto bad = [](const char* w) { throw std::invalid_argument(std::string("detect option ") + w); };
  if (!(wire_width_px >= 0) || wire_width_px > 100) bad("wire_width_px must be 0 (auto) or 0..100");
  if (!(min_contrast_sigma > 0)) bad("min_contrast_sigma must be > 0");
  if (min_cells < 9) bad("min_cells must be >= 9");
  if (!(max_homography_px > 0)) bad("max_homography_px must be > 0");
  if (dewarp && plate_dewarp) bad("dewarp and plate_dewarp: one dewarp at a time");
  if (min_points < 4) bad("min_points must be >= 4");
  if (jobs < 0 || jobs > kMaxJobs) bad("jobs must be 0 (one per core) or 1..256");
  if (!(pixel_pitch_mm >= 0 && pixel_pitch_mm <= 2)) bad("pixel_pitch_mm must be 0 (none) or up to 2 mm");
}

using namespace detail;

namespace {

// How far node i's arms may reach along each wire: the distance to its linked neighbours
// (a wire without one borrows the other's). False if it has no assigned neighbour.
bool arm_reach(const std::vector<Node>& nodes, int i, double reach[2]) {
  const Node& n = nodes[size_t(i)];
  reach[0] = reach[1] = 1e30;
  for (int sl = 0; sl < 4; ++sl) {
    const int j = n.link[sl];
    if (j < 0 || !nodes[size_t(j)].assigned) continue;
    const Eigen::Vector2d st = nodes[size_t(j)].x - n.x;
    const int k =
        std::abs(st.normalized().dot(n.e[0])) > std::abs(st.normalized().dot(n.e[1])) ? 0 : 1;
    reach[k] = std::min(reach[k], st.norm());
  }
  if (reach[0] > 1e29) reach[0] = reach[1];
  if (reach[1] > 1e29) reach[1] = reach[0];
  return reach[0] < 1e29;
}

}  // namespace

ViewDetection detect_view(const cv::Mat& image, const Board& board, const DetectOptions& opt) {
  opt.validate();
  if (image.empty() || image.channels() != 1) {
    ViewDetection det;
    det.reason = "not a single-channel image";
    return det;
  }
  if (const std::string why = detail::refused_plate_dewarp(opt); !why.empty()) {
    ViewDetection det;
    det.reason = why;
    return det;
  }
  cv::Mat f;
  image.convertTo(f, CV_32F);
  return detail::detect_scale_free(f, board, opt);
}

namespace detail {

namespace {

// A filter width within this fraction of the one the wires' measured diameter implies is
// left as it is: on carm_bench_detect's images (found at 0.70 - 0.73 D, fitted there) the
// refit to 0.75 D changed nothing but the time (rms 0.0174 -> 0.0183 px).
constexpr double kRefitTolerance = 0.10;

// The smoothed and flattened images of `f` (wires dark) for filters of width `w` px.
void size_wire_image(const cv::Mat& f, double w, WireImage* c) {
  c->w = w;
  c->g = cv::Mat();  // a fresh buffer: a copy of the previous image may still be in use
  const double sigma = std::max(0.8, 0.5 * w);
  cv::GaussianBlur(f, c->g, cv::Size(0, 0), sigma, sigma, cv::BORDER_REPLICATE);
  const Flattened fl = flatten_background(f, c->g, w, sigma);
  c->flat = fl.flat;
  c->exposed = fl.exposed;
  c->sig_g = fl.sigma;
  c->blur_sigma = sigma;
  c->blur_gain = fl.blur_gain;
  c->quanta = fl.quanta;
}

// Refines every node of `comp` whose arms reach 70 % of the way to its neighbours; a node
// whose fit fails is restored and unassigned. Returns the refined nodes; `refinable`: how
// many were tried.
std::vector<int> refine_grid(const WireImage& c, const std::vector<int>& comp,
                             std::vector<Node>* nodes, int* refinable) {
  std::vector<int> kept;
  *refinable = 0;
  for (int i : comp) {
    Node& n = (*nodes)[size_t(i)];
    double reach[2];
    if (!arm_reach(*nodes, i, reach)) continue;
    ++*refinable;
    const Eigen::Vector2d keep_e0 = n.e[0], keep_e1 = n.e[1], keep_x = n.x;
    if (refine(c, &n, 0.7 * reach[0], 0.7 * reach[1])) {
      kept.push_back(i);
    } else {
      n.x = keep_x;
      n.e[0] = keep_e0;
      n.e[1] = keep_e1;
      n.assigned = false;
    }
  }
  return kept;
}

}  // namespace

ViewDetection detect_at_width(const cv::Mat& f_dark, const Board& board, const DetectOptions& opt,
                              double w_start, bool reestimate, double reestimate_fraction,
                              double* found_at_width) {
  ViewDetection det;
  const cv::Mat& f = f_dark;
  const cv::Size image_size = f.size();
  WireImage c;
  WireImage c_found;  // the images at the width that found the grid: the dots are read there
  c.min_contrast_sigma = opt.min_contrast_sigma;
  double w = w_start;
  Candidates s1;
  std::vector<int> comp;
  // The first attempt's grid, while the second one (at the wires' measured diameter) runs:
  // thin wires in noise (2 px at 3000 quanta) are found at a wider filter and lost at their
  // own width (570 grid nodes at 4.9 px, none at 1.6 px), so a second attempt that finds a
  // contradiction or under half the first one's grid gives way to the first.
  struct Found {
    Candidates s1;
    std::vector<int> comp;
    double w = 0;
  };
  std::optional<Found> first;
  for (int attempt = 0; attempt < 2; ++attempt) {
    size_wire_image(f, w, &c);
    s1 = find_crossings(c);
    det.n_candidates = s1.count;
    std::vector<Node>& nodes = s1.nodes;
    comp.clear();
    int contradictions = 0;
    if (nodes.size() >= 9) {
      link_nodes(&nodes, w);
      comp = consistent_grid(&nodes, &contradictions);
    }
    if (first && (contradictions > 0 || 2 * comp.size() < first->comp.size())) {
      // Back to the first attempt's grid and width; attempt 1 does not re-estimate, and the
      // diameter measured below on the same nodes still sizes the sub-pixel fits.
      det.n_candidates = first->s1.count;
      s1 = std::move(first->s1);
      comp = std::move(first->comp);
      w = first->w;
      size_wire_image(f, w, &c);
    } else {
      if (nodes.size() < 9) break;
      if (contradictions > 0) {
        det.reason = "the crossings' neighbour graph contradicts a grid (" +
                     std::to_string(contradictions) + " inconsistent links)";
        det.n_crossings = int(nodes.size());
        return det;
      }
    }
    // The wires' diameter: the half-maximum width of wire profiles half way between linked
    // crossings (on up to 60 links), reported. When the width was not given, only a clearly
    // different one (1.4x) is acted on: everything is then redone once at that width (the
    // filters sized at 3/4 of it).
    std::vector<double> widths;
    const size_t stride = std::max<size_t>(1, comp.size() / 60);
    for (size_t k = 0; k < comp.size(); k += stride) {
      const Node& a = nodes[size_t(comp[k])];
      for (int sl : {0, 2}) {
        if (a.link[sl] < 0) continue;
        const Eigen::Vector2d step = nodes[size_t(a.link[sl])].x - a.x;
        const double D = wire_diameter(c, a.x + 0.5 * step, step.normalized(), 0.3 * step.norm());
        if (std::isfinite(D)) widths.push_back(D);
      }
    }
    det.wire_diameter_px = widths.size() >= 10 ? median(widths) : 0.0;
    if (found_at_width) *found_at_width = w;
    if (reestimate && det.wire_diameter_px > 0) {
      const double w_est = std::max(1.5, reestimate_fraction * det.wire_diameter_px);
      if (attempt == 0 && (w_est >= 1.4 * w || w_est <= w / 1.4)) {
        first = Found{s1, comp, w};
        w = w_est;
        continue;
      }
      // Close enough to keep the crossings, not to fit them: the sub-pixel fits run with
      // the filters sized by the wires' own diameter, whatever width found the grid
      // (search.hpp, fit_width_per_diameter).
      std::vector<double> cnr;  // the arms' darkness over the raw image's pixel noise
      for (int i : comp) cnr.push_back(nodes[size_t(i)].depth * c.blur_gain / c.sig_g);
      const double w_fit =
          std::max(1.5, fit_width_per_diameter(median(cnr)) * det.wire_diameter_px);
      if (std::abs(w_fit / w - 1) > kRefitTolerance) {
        w = w_fit;
        c_found = c;
        size_wire_image(f, w, &c);
      }
    }
    // Refine every grid node with arms reaching 70% of the way to its neighbours.
    // The unrefined nodes, for a refit at the width that found the grid (below).
    const std::vector<Node> unrefined = c_found.g.empty() ? std::vector<Node>() : nodes;
    int refinable = 0;
    std::vector<int> kept = refine_grid(c, comp, &nodes, &refinable);
    // A refit that loses many nodes is undone (dense, dark copper wires at 600 quanta lost
    // 2 of 13 labelled views at 0.75 D): the width that found the grid fits it instead
    // when it keeps more.
    if (!c_found.g.empty() && kept.size() < 0.9 * refinable) {
      std::vector<Node> at_found = unrefined;
      std::vector<int> kept_found = refine_grid(c_found, comp, &at_found, &refinable);
      if (kept_found.size() > kept.size()) {
        kept = kept_found;
        nodes = at_found;
        c = c_found;
        w = c.w;
        c_found = WireImage();
      }
    }
    comp = kept;
    det.n_crossings = int(nodes.size());
    det.wire_width_px = w;
    break;
  }
  std::vector<Node>& nodes = s1.nodes;
  // An image intensifier's distortion (up to about a third of a cell at the edge) stays
  // inside a looser bound; one cell off never does.
  comp = drop_off_grid(nodes, comp, opt.dewarp || opt.plate_dewarp ? 0.4 : 0.25);
  det.n_grid = int(comp.size());
  if (comp.size() < 9) {
    det.reason = "no wire grid found (" + std::to_string(s1.nodes.size()) +
                 " crossing-like spots, " + std::to_string(comp.size()) + " on a grid)";
    return det;
  }
  // The dots at the width that found the grid: copper wires at 600 quanta fitted at
  // 0.75 D but read there lost 2 of 13 labelled views.
  const CodeLabel label =
      label_from_code(c_found.g.empty() ? c : c_found, nodes, comp, board, opt.min_cells);
  det.n_cells_seen = label.n_cells_seen;
  det.code_errors = label.errors;
  det.code_second_best = label.second_best;
  if (!label.ok) {
    det.reason = label.reason;
    return det;
  }
  det.symmetry = label.symmetry;
  const Eigen::Matrix2i& A = label.A;
  const Eigen::Vector2i& Tp = label.T;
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
  {  // Points the ring test cannot or did not find: the outer ring's T- and L-junctions,
     // missed crossings (border.hpp). The homography check below covers them too.
    const std::vector<DetectedPoint> more = recover_points(c, board, det.points, A, Tp);
    det.n_recovered = int(more.size());
    for (const DetectedPoint& p : more) {
      const Eigen::Vector3d X = board.points.at(p.id);
      det.points.push_back(p);
      src.emplace_back(float(X.x()), float(X.y()));
      dst.emplace_back(float(p.u), float(p.v));
    }
  }
  if (opt.dewarp) {
    // Fit D(H(X)) to the labelled points, keep its inliers, undistort them; the homography
    // check below then runs on the undistorted points.
    if (!dewarp_labelled_points(&det, board.points, image_size.width, image_size.height,
                                opt.dewarp_options))
      return det;
    src.clear();
    dst.clear();
    for (const DetectedPoint& p : det.points) {
      const Eigen::Vector3d& X = board.points.at(p.id);
      src.emplace_back(float(X.x()), float(X.y()));
      dst.emplace_back(float(p.u), float(p.v));
    }
  }
  if (opt.plate_dewarp) {
    // The plate's dewarp of this position (plate_image_dewarp.hpp); the homography check
    // below runs on the undistorted points.
    detail::apply_plate_dewarp(&det.points, opt.plate_dewarp->dewarp);
    src.clear();
    dst.clear();
    for (const DetectedPoint& p : det.points) {
      const Eigen::Vector3d& X = board.points.at(p.id);
      src.emplace_back(float(X.x()), float(X.y()));
      dst.emplace_back(float(p.u), float(p.v));
    }
  }
  // One homography must carry the board onto every labelled point (a planar board, no
  // distortion assumed, or dewarped above): points beyond max_homography_px are dropped.
  // The first pass is RANSAC: a part of the grid linked one cell off across an occluder
  // (labels shifted by one) must not drag a least-squares fit off the true part.
  for (int pass = 0; pass < 4 && src.size() >= 4; ++pass) {
    const bool robust = pass == 0 && src.size() >= 8;
    const cv::Mat Hm = robust ? cv::findHomography(src, dst, cv::RANSAC, opt.max_homography_px,
                                                   cv::noArray(), 2000, 0.999)
                              : cv::findHomography(src, dst, 0);
    if (Hm.empty()) break;
    std::vector<cv::Point2f> proj;
    cv::perspectiveTransform(src, proj, Hm);
    std::vector<double> err(src.size());
    for (size_t k = 0; k < src.size(); ++k)
      err[k] = std::hypot(proj[k].x - dst[k].x, proj[k].y - dst[k].y);
    // After the robust pass, also 5 robust sigmas of the residuals (a radial median is
    // 1.18 sigma), at least 0.25 px: a crossing pulled by clutter is dropped, not kept.
    const double cut =
        robust ? opt.max_homography_px
               : std::min(opt.max_homography_px, std::max(0.25, 5 * median(err) / 1.1774));
    std::vector<cv::Point2f> s2, d2;
    std::vector<DetectedPoint> p2;
    double ss = 0;
    for (size_t k = 0; k < src.size(); ++k) {
      const double e = err[k];
      if (e <= cut) {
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
}  // namespace detail

Dataset detect_dataset(const std::vector<std::string>& images, const Board& board,
                       const DetectOptions& opt) {
  return detect_dataset(images, board, opt, {}, nullptr, nullptr, nullptr);
}

namespace {

// One file read and detected by a worker: its header and its frames' detections, or what
// reading it threw (rethrown in file order, so errors come as they did on one thread).
struct FileDetections {
  ImageMeta meta;
  std::vector<ViewDetection> frames;
  std::exception_ptr error;
  bool done = false;
};

// read_image_frames swaps std::cerr's buffer around OpenCV's decoder (imageio.cpp): the
// reads take turns, the detections do not.
std::mutex g_read_mutex;

FileDetections read_and_detect(const std::string& path, const Phantom& phantom,
                               const DetectOptions& opt, const DetectGeometry* geometry) {
  FileDetections r;
  try {
    std::vector<cv::Mat> frames;
    {
      const std::lock_guard<std::mutex> lock(g_read_mutex);
      frames = read_image_frames(path, &r.meta);  // throws ImageError naming the file
    }
    GeometryOverride ov;
    if (geometry) {
      ov.alpha_deg = geometry->alpha_deg;
      ov.beta_deg = geometry->beta_deg;
      ov.sid_mm = geometry->sid_mm;
    }
    require_geometry(&r.meta, path, ov);
    DetectOptions o = opt;
    if (geometry) o.plate_dewarp = geometry->plate_dewarp;
    // A DICOM photometric tag gives the polarity (MONOCHROME1 stores it inverted); only
    // files without one (PNG, TIFF) have it decided from the image.
    if (opt.auto_polarity && r.meta.photometric == "MONOCHROME1") o.wires_dark = !opt.wires_dark;
    if (opt.auto_polarity &&
        (r.meta.photometric == "MONOCHROME1" || r.meta.photometric == "MONOCHROME2"))
      o.polarity_from_image = false;
    const BeadPhantom* beads = std::get_if<BeadPhantom>(&phantom);
    const bool volume = beads && beads->layout == BeadLayout::Volume;
    for (const cv::Mat& frame : frames)
      r.frames.push_back(volume ? detect_volume_frame(frame, *beads, o, r.meta)
                                : detect_phantom_view(frame, phantom, o));
  } catch (...) {
    r.error = std::current_exception();
  }
  return r;
}

// OpenCV's own thread pool off while our workers run (each would otherwise fan its
// filters out over every core again), restored after.
class OpenCvThreadsOff {
 public:
  OpenCvThreadsOff() : saved_(cv::getNumThreads()) { cv::setNumThreads(1); }
  ~OpenCvThreadsOff() { cv::setNumThreads(saved_); }
  OpenCvThreadsOff(const OpenCvThreadsOff&) = delete;
  OpenCvThreadsOff& operator=(const OpenCvThreadsOff&) = delete;

 private:
  int saved_;
};

// Files handed out in order to `n` threads; take(i) waits for file i. The destructor
// stops handing out files and joins, so an early error (rethrown by the caller) waits only
// for the files already being detected.
class DetectPool {
 public:
  DetectPool(const std::vector<std::string>& images, const Phantom& phantom, const DetectOptions& opt,
             const std::vector<DetectGeometry>& geometry, int n)
      : results_(images.size()) {
    for (int t = 0; t < n; ++t)
      threads_.emplace_back([this, &images, &phantom, &opt, &geometry] {
        for (;;) {
          const size_t i = next_.fetch_add(1);
          if (i >= images.size() || stop_.load()) return;
          FileDetections r =
              read_and_detect(images[i], phantom, opt, i < geometry.size() ? &geometry[i] : nullptr);
          r.done = true;
          {
            const std::lock_guard<std::mutex> lock(mutex_);
            results_[i] = std::move(r);
          }
          ready_.notify_all();
        }
      });
  }
  ~DetectPool() {
    stop_.store(true);
    for (std::thread& t : threads_) t.join();
  }
  DetectPool(const DetectPool&) = delete;
  DetectPool& operator=(const DetectPool&) = delete;

  FileDetections take(size_t i) {
    std::unique_lock<std::mutex> lock(mutex_);
    ready_.wait(lock, [&] { return results_[i].done; });
    return std::move(results_[i]);
  }

 private:
  std::vector<FileDetections> results_;
  std::atomic<size_t> next_{0};
  std::atomic<bool> stop_{false};
  std::mutex mutex_;
  std::condition_variable ready_;
  std::vector<std::thread> threads_;  // last: started after the members they use
};

}  // namespace

int resolve_jobs(int jobs) {
  if (jobs > 0) return jobs;
  return std::max(1, int(std::thread::hardware_concurrency()));
}

Dataset detect_dataset(const std::vector<std::string>& images, const Board& board,
                       const DetectOptions& opt, const std::vector<DetectGeometry>& geometry,
                       void (*progress)(const std::string&, void*), void* user,
                       std::vector<ViewDetection>* detections) {
  return detect_dataset(images, Phantom(board), opt, geometry, progress, user, detections);
}

Dataset detect_dataset(const std::vector<std::string>& images, const Phantom& phantom,
                       const DetectOptions& opt, const std::vector<DetectGeometry>& geometry,
                       void (*progress)(const std::string&, void*), void* user,
                       std::vector<ViewDetection>* detections) {
  opt.validate();
  const BeadPhantom* beads = std::get_if<BeadPhantom>(&phantom);
  const bool volume = beads && beads->layout == BeadLayout::Volume;
  if (volume && opt.dewarp)
    throw std::invalid_argument(beads->name +
                                ": --dewarp fits one homography to a view's "
                                "points, which a 3-D bead phantom's do not follow; behind an "
                                "intensifier use a dewarp plate (--dewarp-plate FILE "
                                "--dewarp-images DIR), give points that are already "
                                "undistorted, or leave --dewarp out");
  {
    // Every file's geometry judged from its header first: one message for the run.
    std::vector<GeometryOverride> ov(geometry.size());
    for (size_t i = 0; i < geometry.size(); ++i)
      ov[i].alpha_deg = geometry[i].alpha_deg, ov[i].beta_deg = geometry[i].beta_deg,
      ov[i].sid_mm = geometry[i].sid_mm;
    require_geometry_all(images, ov);
  }
  Dataset d;
  d.readout = run_readout(images, opt.readout ? &*opt.readout : nullptr, &d.warnings);
  d.dewarped = opt.dewarp;
  for (const DetectGeometry& g : geometry) d.dewarped |= g.plate_dewarp != nullptr;
  d.phantom = beads ? bead_points(*beads) : std::get<Board>(phantom).points;
  d.phantom_name = beads ? beads->name : std::get<Board>(phantom).name;
  auto say = [&](const std::string& s) {
    if (progress) progress(s, user);
  };
  // The files are detected on `jobs` threads but taken here in file order: the dataset,
  // its warnings, the progress lines and the first error are those of one thread.
  const int jobs = int(std::min<size_t>(size_t(resolve_jobs(opt.jobs)), images.size()));
  std::optional<OpenCvThreadsOff> opencv_off;
  std::optional<DetectPool> pool;
  if (jobs > 1) {
    opencv_off.emplace();
    pool.emplace(images, phantom, opt, geometry, jobs);
  }
  std::string spacing_from;  // the file the dataset's pixel spacing came from
  std::vector<std::string> empty_spacing;  // files whose pitch tag is present but empty
  std::string empty_spacing_tag;
  for (size_t i = 0; i < images.size(); ++i) {
    const std::string& path = images[i];
    FileDetections file =
        pool ? pool->take(i)
             : read_and_detect(path, phantom, opt, i < geometry.size() ? &geometry[i] : nullptr);
    if (file.error) std::rethrow_exception(file.error);
    const ImageMeta& meta = file.meta;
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
    // An empty pitch tag means "unknown": the file is read, and the dataset says so.
    if (meta.spacing_tag.status == TagStatus::empty) {
      empty_spacing.push_back(path);
      empty_spacing_tag = meta.spacing_tag.tag;
    }
    if (meta.has_spacing) {
      if (d.pixel_spacing_mm == 0) {
        d.pixel_spacing_mm = meta.pixel_spacing_mm;
        spacing_from = path;
      } else if (std::abs(meta.pixel_spacing_mm - d.pixel_spacing_mm) > 1e-6 * d.pixel_spacing_mm) {
        throw ImageError(path + ": Imager Pixel Spacing (0018,1164) " +
                         std::to_string(meta.pixel_spacing_mm) + " mm differs from " +
                         spacing_from + "'s " + std::to_string(d.pixel_spacing_mm) +
                         " mm; one dataset needs one detector (binning or zoom changed?)");
      }
    }
    for (size_t fr = 0; fr < file.frames.size(); ++fr) {
      const std::string name =
          file.frames.size() > 1 ? path + " frame " + std::to_string(fr + 1) : path;
      ViewDetection& det = file.frames[fr];
      if (detections) detections->push_back(det);
      if (!det.ok) {
        const std::string msg =
            name + (volume ? ": no usable 3-D phantom view: " : beads ? ": no usable plate: " : ": no usable board: ") +
            det.reason;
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
      if (beads)
        std::snprintf(buf, sizeof buf,
                      "[%zu/%zu] %s: %zu beads, centre sigma %.3f px, %s rms %.3f px, "
                      "coverage %.0f%%, bead %.1f px (beads %s)",
                      i + 1, images.size(), name.c_str(), det.points.size(), det.local_fit_rms_px,
                      volume ? "camera refit" : "homography",
                      det.homography_rms_px, 100 * det.coverage, det.wire_diameter_px,
                      det.wires_dark ? "dark" : "bright");
      else
        std::snprintf(
            buf, sizeof buf,
            "[%zu/%zu] %s: %zu points, line-fit rms %.3f px, homography rms %.3f px, coverage "
            "%.0f%%, wire %.1f px (filters at %.1f px, wires %s)",
            i + 1, images.size(), name.c_str(), det.points.size(), det.local_fit_rms_px,
            det.homography_rms_px, 100 * det.coverage, det.wire_diameter_px, det.wire_width_px,
            det.wires_dark ? "dark" : "bright");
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
  if (!empty_spacing.empty())  // once for the run, with a count
    d.warnings.push_back(empty_spacing_warning(empty_spacing, empty_spacing_tag, images.size()));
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
