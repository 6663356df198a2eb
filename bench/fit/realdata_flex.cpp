// carm-bench-realdata-flex: every method on the same real gantry in one run (issue 8).
// The data: CONRAD's Siemens Artis run (494 calibrated matrices, docs/realdata.md); a
// virtual phantom is projected through the calibrated views' real matrices (0.1 px noise)
// and every method is judged at the held-out views with fitter/truth's lattice metric.
//   P1  lattice phantom, every 8th view of the run calibrated (62), the rest held out (432)
//   P2  lattice, each 60 deg part of the run, every 5th view calibrated, the rest held out
//   P3  the paper's planar board, the same parts, every 5th view, the models fitted with the
//       file's secondary, with it rounded to 0.1 deg, and with one constant secondary
// Methods: M2 (and M3, which one SID cannot support: its error is printed), per-view (at the
// calibrated views), lookup tables of the calibrated views' cameras interpolated in alpha
// (DLT cameras with the 3-D lattice, carm's per-view cameras with either phantom, and the
// TRUE matrices: the table's best case), the true matrices' view-to-view jitter (second
// differences), and flex (printed as not available while calibrate() refuses it).
// Usage: carm-bench-realdata-flex [--table PROJTABLE.txt] [--protocol all|p1|p2|p3] [--quick]
//                                 [--noise PX] [--seed N]
#include "calib/calibrate.hpp"
#include "import_projtable/camera_dlt.hpp"
#include "import_projtable/camera_lut.hpp"
#include "import_projtable/projtable.hpp"
#include "truth/truth.hpp"

#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <map>
#include <sstream>
#include <string>
#include <vector>

using namespace carm::fit;

namespace {

// The three 60 deg parts of the centred run (-98.6 .. 98.6 deg written primary).
const std::vector<std::pair<double, double>> kParts = {{-90, -30}, {-30, 30}, {30, 90}};

double now_s() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

struct Row {
  std::string method, where;
  bool ok = false;
  TruthSummary s;
  std::string failure;  // when !ok
  double seconds = 0;
};

// One import: the dataset, the true matrices and the metric's lattice.
struct Case {
  Imported imp;
  std::vector<ViewKey> cal_keys, held_keys;
  std::vector<Mat34> cal_P, held_P;
  std::map<int, const ImportTruthView*> by_table_index;  // the part's views
  std::vector<Vec3> lattice;
};

Case make_case(const ProjTable& table, const ImportOptions& io) {
  Case c;
  c.imp = import_projtable(table, io);
  for (const ImportTruthView& v : c.imp.calibrated) {
    c.cal_keys.push_back({v.alpha_deg, v.beta_deg, v.sid_mm});
    c.cal_P.push_back(v.P);
  }
  for (const ImportTruthView& v : c.imp.holdout) {
    c.held_keys.push_back({v.alpha_deg, v.beta_deg, v.sid_mm});
    c.held_P.push_back(v.P);
  }
  for (const auto* list : {&c.imp.calibrated, &c.imp.holdout})
    for (const ImportTruthView& v : *list) c.by_table_index[v.table_index] = &v;
  c.lattice = lattice_around(c.imp.isocentre, 100.0, 5);
  return c;
}

TrueCamera real_camera(const Case& c) {
  return [&c](double alpha, double, double) -> Mat34 {
    for (const auto& [i, v] : c.by_table_index)
      if (std::abs(v->alpha_deg - alpha) < 1e-9) return v->P;
    throw std::runtime_error("no real view at alpha " + std::to_string(alpha));
  };
}

// A fitted model's error at `keys`; a refused fit becomes a row with its message.
Row model_row(const std::string& method, const Case& c, ModelKind kind, bool at_calibrated,
              FitResult* fit_out = nullptr) {
  Row r;
  r.method = method;
  r.where = at_calibrated ? "calibrated" : "held out";
  const double t0 = now_s();
  std::fprintf(stderr, "  fitting %s ...\n", method.c_str());  // progress
  try {
    FitOptions fo;
    fo.kind = kind;
    FitResult fit = calibrate(c.imp.data, fo);
    r.s = model_truth_error(fit.model, at_calibrated ? c.cal_keys : c.held_keys, real_camera(c),
                            c.lattice);
    r.ok = true;
    if (kind == ModelKind::M2 || kind == ModelKind::M3)
      r.method += " (" + std::to_string(fit.model.u0_poly.degree) + ", " +
                  std::to_string(fit.model.v0_poly.degree) + ")";
    if (fit_out) *fit_out = std::move(fit);
  } catch (const QualityGateError& e) {
    r.failure = std::string("refused by the quality gate: ") + e.what();
  } catch (const FitError& e) {
    r.failure = std::string("not available (") + e.what() + ")";
  } catch (const std::exception& e) {
    r.failure = std::string("failed: ") + e.what();
  }
  r.seconds = now_s() - t0;
  return r;
}

// fn() in a child process: the flex engine is being written, and a crash inside it must
// become a row of the table, not the end of the benchmark. The row comes back over a pipe.
Row isolated(const std::string& method, const std::function<Row()>& fn) {
  std::fflush(stdout);
  std::fflush(stderr);
  int fd[2];
  if (pipe(fd) != 0) return fn();
  const pid_t pid = fork();
  if (pid < 0) {
    close(fd[0]);
    close(fd[1]);
    return fn();
  }
  if (pid == 0) {
    close(fd[0]);
    const Row r = fn();
    std::string msg = std::to_string(r.ok) + "\n" + std::to_string(r.s.views.size()) + "\n";
    char buf[128];
    std::snprintf(buf, sizeof buf, "%.17g %.17g %.17g %.17g\n", r.s.mean_px,
                  r.s.worst_view_mean_px, r.s.max_px, r.seconds);
    msg += buf + r.method + "\n" + r.where + "\n" + r.failure;
    for (std::size_t off = 0; off < msg.size();) {
      const ssize_t n = write(fd[1], msg.data() + off, msg.size() - off);
      if (n <= 0) break;
      off += static_cast<std::size_t>(n);
    }
    _exit(0);
  }
  close(fd[1]);
  std::string msg;
  char buf[4096];
  for (ssize_t n; (n = read(fd[0], buf, sizeof buf)) > 0;) msg.append(buf, static_cast<std::size_t>(n));
  close(fd[0]);
  int status = 0;
  waitpid(pid, &status, 0);
  Row r;
  r.method = method;
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0 || msg.empty()) {
    r.failure = WIFSIGNALED(status)
                    ? "not available (calibrate() crashed with signal " +
                          std::to_string(WTERMSIG(status)) + " in a child process)"
                    : "not available (the child process gave no result)";
    return r;
  }
  std::istringstream in(msg);
  std::size_t n_views = 0;
  in >> r.ok >> n_views >> r.s.mean_px >> r.s.worst_view_mean_px >> r.s.max_px >> r.seconds;
  in.ignore(1);
  std::getline(in, r.method);
  std::getline(in, r.where);
  std::getline(in, r.failure, '\0');
  r.s.views.resize(n_views);
  return r;
}

Row lut_row(const std::string& method, const Case& c, const std::vector<Mat34>& cal_cameras) {
  Row r;
  r.method = method;
  r.where = "held out";
  const double t0 = now_s();
  std::vector<std::pair<double, Mat34>> entries;
  for (std::size_t j = 0; j < cal_cameras.size(); ++j)
    entries.push_back({c.cal_keys[j].alpha_deg, cal_cameras[j]});
  const CameraLut lut(entries, c.imp.isocentre);
  std::vector<Mat34> P;
  for (const ViewKey& k : c.held_keys) P.push_back(lut.at(k.alpha_deg));
  r.s = matrices_truth_error(c.held_keys, c.held_P, P, c.lattice);
  r.ok = true;
  r.seconds = now_s() - t0;
  return r;
}

// The true matrices' jitter: each held-out view against the line through its two table
// neighbours (i - 1, i + 1), at its own alpha. For a smooth sweep plus independent per-view
// noise of size sigma this is sigma * sqrt(1.5) (the view's own noise and half of each
// neighbour's); docs/realdata.md.
Row jitter_row(const Case& c) {
  Row r;
  r.method = "true-matrix jitter (2nd difference)";
  r.where = "held out";
  std::vector<ViewKey> keys;
  std::vector<Mat34> P_true, P_pred;
  for (const ImportTruthView& v : c.imp.holdout) {
    const auto prev = c.by_table_index.find(v.table_index - 1);
    const auto next = c.by_table_index.find(v.table_index + 1);
    if (prev == c.by_table_index.end() || next == c.by_table_index.end()) continue;
    const CameraLut pair({{prev->second->alpha_deg, prev->second->P},
                          {next->second->alpha_deg, next->second->P}},
                         c.imp.isocentre);
    keys.push_back({v.alpha_deg, v.beta_deg, v.sid_mm});
    P_true.push_back(v.P);
    P_pred.push_back(pair.at(v.alpha_deg));
  }
  r.s = matrices_truth_error(keys, P_true, P_pred, c.lattice);
  r.ok = true;
  return r;
}

// The per-view model's cameras at the calibrated views, as matrices.
std::vector<Mat34> model_cameras(const Model& m, const std::vector<ViewKey>& keys) {
  std::vector<Mat34> P;
  for (const ViewKey& k : keys) {
    Pose pose;
    if (reference_eval(m, k.alpha_deg, k.beta_deg, k.sid_mm, &pose) != EvalStatus::Ok)
      throw std::runtime_error("the per-view model cannot answer at a calibrated view");
    P.push_back(pose.P);
  }
  return P;
}

// 3x4 cameras from each calibrated view's lattice points (DLT + LM), and their error.
std::vector<Mat34> dlt_cameras(const Case& c) {
  std::vector<Mat34> P;
  for (const DatasetView& v : c.imp.data.views) {
    std::vector<Vec3> X;
    std::vector<Eigen::Vector2d> uv;
    for (const ImagePoint& p : v.points) {
      X.push_back(c.imp.data.phantom.at(p.id));
      uv.push_back({p.u, p.v});
    }
    P.push_back(dlt_camera(X, uv));
  }
  return P;
}

// The alpha of the view with the largest mean error, as text ("" when the views' figures
// were not kept, as in the mean over parts).
std::string worst_alpha(const TruthSummary& s) {
  const ViewTruthError* w = nullptr;
  for (const ViewTruthError& v : s.views)
    if (!w || v.mean_px > w->mean_px) w = &v;
  if (!w || w->mean_px != s.worst_view_mean_px) return "";
  char buf[32];
  std::snprintf(buf, sizeof buf, " (%.1f)", w->alpha_deg);
  return buf;
}

void print_rows(const std::vector<Row>& rows) {
  std::printf("| method | views | mean px | worst view mean px (its alpha) | max px | s |\n");
  std::printf("| --- | --- | ---: | ---: | ---: | ---: |\n");
  for (const Row& r : rows) {
    if (r.ok)
      std::printf("| %s | %zu %s | %.3f | %.3f%s | %.3f | %.1f |\n", r.method.c_str(),
                  r.s.views.size(), r.where.c_str(), r.s.mean_px, r.s.worst_view_mean_px,
                  worst_alpha(r.s).c_str(), r.s.max_px, r.seconds);
    else
      std::printf("| %s | %s | - | - | - | %.1f |\n", r.method.c_str(), r.failure.c_str(),
                  r.seconds);
  }
  std::fflush(stdout);
}

// Every method on one part: the models fitted once per secondary protocol (the dataset's
// points are the same: the noise does not depend on the read-outs), the beta-independent
// methods (per-view, tables, jitter) once.
std::vector<Row> run_part(const ProjTable& table, ImportOptions io,
                          const std::vector<std::string>& secondaries, bool try_m3) {
  std::vector<Row> rows;
  const bool tag = secondaries.size() > 1;
  Case first;
  for (std::size_t k = 0; k < secondaries.size(); ++k) {
    io.secondary = secondaries[k];
    Case c = make_case(table, io);
    const std::string sfx = tag ? ", secondary " + secondaries[k] : "";
    rows.push_back(model_row("M2" + sfx, c, ModelKind::M2, false));
    if (try_m3) rows.push_back(model_row("M3" + sfx, c, ModelKind::M3, false));
    rows.push_back(isolated("flex" + sfx, [&] { return model_row("flex" + sfx, c, ModelKind::Flex, false); }));
    if (k == 0) first = std::move(c);
  }
  const Case& c = first;
  FitResult pv;
  Row pv_row = model_row("per-view (carm's, square pixels)", c, ModelKind::PerView, true, &pv);
  rows.push_back(pv_row);
  if (io.phantom == "lattice") {
    const double t0 = now_s();
    const std::vector<Mat34> dlt = dlt_cameras(c);
    Row d;
    d.method = "per-view DLT (3x4, 11 parameters)";
    d.where = "calibrated";
    d.s = matrices_truth_error(c.cal_keys, c.cal_P, dlt, c.lattice);
    d.ok = true;
    d.seconds = now_s() - t0;
    rows.push_back(d);
    rows.push_back(lut_row("LUT of the DLT cameras", c, dlt));
  }
  if (pv_row.ok)
    rows.push_back(lut_row("LUT of carm's per-view cameras", c, model_cameras(pv.model, c.cal_keys)));
  rows.push_back(lut_row("LUT of the TRUE matrices (best case)", c, c.cal_P));
  rows.push_back(jitter_row(c));
  const double jitter_sigma = rows.back().s.mean_px / std::sqrt(1.5);
  double lo = 1e9, hi = -1e9;
  int beyond = 0;
  for (const ViewKey& k : c.cal_keys) lo = std::min(lo, k.alpha_deg), hi = std::max(hi, k.alpha_deg);
  for (const ViewKey& k : c.held_keys) beyond += k.alpha_deg < lo || k.alpha_deg > hi;
  std::printf("%zu calibrated, %zu held out (%d beyond the calibrated span: the tables "
              "extrapolate there), alpha %.2f .. %.2f deg\n",
              c.cal_keys.size(), c.held_keys.size(), beyond, lo, hi);
  print_rows(rows);
  std::printf("jitter of one view about a smooth sweep, if independent between views: "
              "2nd difference / sqrt(1.5) = %.3f px\n", jitter_sigma);
  return rows;
}

// The mean over parts of each method (the rows are parallel across parts).
void print_mean_of_parts(const std::vector<std::vector<Row>>& parts) {
  std::vector<Row> mean = parts.front();
  for (std::size_t i = 0; i < mean.size(); ++i) {
    TruthSummary s;
    std::size_t n_views = 0;
    for (const auto& p : parts) {
      if (!p[i].ok) {
        mean[i].ok = false;
        mean[i].failure = p[i].failure;
        break;
      }
      s.mean_px += p[i].s.mean_px / static_cast<double>(parts.size());
      s.worst_view_mean_px = std::max(s.worst_view_mean_px, p[i].s.worst_view_mean_px);
      s.max_px = std::max(s.max_px, p[i].s.max_px);
      n_views += p[i].s.views.size();
    }
    s.views.resize(n_views);
    mean[i].s = s;
    mean[i].seconds = 0;
    for (const auto& p : parts) mean[i].seconds += p[i].seconds;
    // M2's CV degrees differ by part: the name without them.
    if (mean[i].method.rfind("M2", 0) == 0) {
      const auto paren = mean[i].method.find(" (");
      if (paren != std::string::npos) mean[i].method.erase(paren);
    }
  }
  std::printf("\nMean over the %zu parts (mean of the parts' means; worst and max over all):\n",
              parts.size());
  print_rows(mean);
}

[[noreturn]] void usage(const std::string& why) {
  std::fprintf(stderr,
               "carm-bench-realdata-flex: %s\nusage: carm-bench-realdata-flex [--table "
               "PROJTABLE.txt] [--protocol all|p1|p2|p3] [--quick] [--noise PX] [--seed N]\n"
               "  --quick: P2 and P3 on the middle part (-30..30 deg) only\n",
               why.c_str());
  std::exit(2);
}

}  // namespace

int main(int argc, char** argv) {
  std::string table_path = CARM_DEFAULT_PROJTABLE, protocol = "all";
  bool quick = false;
  double noise = 0.1;
  long seed = 1;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) usage(a + " needs a value");
      return argv[++i];
    };
    auto number = [&]() -> double {
      const std::string v = value();
      char* end = nullptr;
      const double x = std::strtod(v.c_str(), &end);
      if (v.empty() || *end || !std::isfinite(x)) usage(a + ": expected a number, got \"" + v + "\"");
      return x;
    };
    if (a == "--table") table_path = value();
    else if (a == "--protocol") protocol = value();
    else if (a == "--quick") quick = true;
    else if (a == "--noise") noise = number();
    else if (a == "--seed") seed = static_cast<long>(number());
    else if (a == "-h" || a == "--help") usage("the figures of docs/realdata.md, \"Every method on the same data\"");
    else usage("unknown argument " + a);
  }
  if (protocol != "all" && protocol != "p1" && protocol != "p2" && protocol != "p3")
    usage("--protocol must be all, p1, p2 or p3, not \"" + protocol + "\"");
  if (!(noise >= 0) || seed < 0) usage("--noise must be >= 0 px and --seed >= 0");

  ProjTable table;
  try {
    table = read_projtable(table_path);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "carm-bench-realdata-flex: %s\n(give the CONRAD projTable with --table)\n",
                 e.what());
    return 1;
  }
  ImportOptions base;
  base.noise_px = noise;
  base.seed = static_cast<std::uint64_t>(seed);
  const auto parts = quick ? std::vector<std::pair<double, double>>{kParts[1]} : kParts;
  const double t0 = now_s();
  std::printf("carm-bench-realdata-flex: %s, %zu views; noise %.2f px, seed %ld%s\n",
              table_path.c_str(), table.views.size(), noise, seed, quick ? ", --quick" : "");
  try {
    if (protocol == "all" || protocol == "p1") {
      std::printf("\n## P1: lattice, every 8th view of the run, secondary constant\n");
      ImportOptions io = base;
      io.stride = 8;
      run_part(table, io, {"constant"}, true);
    }
    for (const char* p : {"p2", "p3"}) {
      if (protocol != "all" && protocol != p) continue;
      const bool board = std::string(p) == "p3";
      std::vector<std::vector<Row>> rows;
      for (const auto& [lo, hi] : parts) {
        std::printf("\n## %s: %s, primary %.0f .. %.0f deg, every 5th view\n", board ? "P3" : "P2",
                    board ? "the paper's board" : "lattice", lo, hi);
        ImportOptions io = base;
        io.stride = 5;
        io.primary_lo_deg = lo;
        io.primary_hi_deg = hi;
        io.phantom = board ? "board" : "lattice";
        rows.push_back(run_part(table, io,
                                board ? std::vector<std::string>{"file", "round", "constant"}
                                      : std::vector<std::string>{"constant"},
                                false));
      }
      if (rows.size() > 1) print_mean_of_parts(rows);
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "carm-bench-realdata-flex: %s\n", e.what());
    return 1;
  }
  std::printf("\ntotal %.0f s\n", now_s() - t0);
  return 0;
}
