#include "truth/truth.hpp"

#include "json/json_strict.hpp"

#include <cjson/cJSON.h>

#include <Eigen/Dense>

#include <cmath>
#include <fstream>
#include <limits>
#include <memory>
#include <sstream>

#include "util/decimals.hpp"  // exact_text

namespace carm::fit {

TruthError truth_error_px(const Mat34& P_true, const Mat34& P_fit,
                          const std::vector<Vec3>& lattice) {
  // project() tests Z > 0, which assumes a positive scale; normalise the sign first, by the
  // lattice's centroid in front (not by det P[:, :3] > 0: a camera of a mirrored read-out,
  // F K [R | t], has det < 0 at a positive scale).
  Vec3 centroid = Vec3::Zero();
  for (const Vec3& X : lattice) centroid += X / static_cast<double>(lattice.size());
  const auto in_front = [&](const Mat34& P) {
    return P.row(2).dot(centroid.homogeneous()) < 0 ? Mat34(-P) : P;
  };
  const Mat34 Pt = in_front(P_true), Pf = in_front(P_fit);
  TruthError e;
  int n = 0;
  for (const Vec3& X : lattice) {
    Eigen::Vector2d ut, uf;
    if (!project(Pt, X, &ut)) continue;
    const double d = project(Pf, X, &uf) ? (ut - uf).norm()
                                         : std::numeric_limits<double>::infinity();
    e.mean_px += d;
    e.max_px = std::max(e.max_px, d);
    ++n;
  }
  if (n == 0) throw std::invalid_argument("truth_error_px: no lattice point in front of the camera");
  e.mean_px /= n;
  return e;
}

double mean_truth_error_px(const Mat34& P_true, const Mat34& P_fit,
                           const std::vector<Vec3>& lattice) {
  return truth_error_px(P_true, P_fit, lattice).mean_px;
}

namespace {

[[noreturn]] void fail(const std::string& path, const std::string& what) {
  throw TruthFileError(path + ": " + what);
}

double number(const std::string& path, const cJSON* obj, const char* key,
              const std::string& where, bool required = true, double fallback = 0.0) {
  const cJSON* it = cJSON_GetObjectItemCaseSensitive(obj, key);
  if (!it) {
    if (!required) return fallback;
    fail(path, where + ": missing \"" + key + "\"");
  }
  if (!cJSON_IsNumber(it) || !std::isfinite(it->valuedouble))
    fail(path, where + ": \"" + key + "\" is not a finite number");
  return it->valuedouble;
}

// A 3x4 matrix as [[4], [4], [4]] or as 12 numbers, row-major.
Mat34 matrix34(const std::string& path, const cJSON* it, const std::string& where) {
  Mat34 P;
  std::vector<double> v;
  if (cJSON_IsArray(it)) {
    const cJSON* row;
    cJSON_ArrayForEach(row, it) {
      if (cJSON_IsArray(row)) {
        const cJSON* x;
        cJSON_ArrayForEach(x, row) {
          if (!cJSON_IsNumber(x)) fail(path, where + ": \"P\" holds a non-number");
          v.push_back(x->valuedouble);
        }
      } else if (cJSON_IsNumber(row)) {
        v.push_back(row->valuedouble);
      } else {
        fail(path, where + ": \"P\" holds a non-number");
      }
    }
  }
  if (v.size() != 12) fail(path, where + ": \"P\" must be a 3x4 matrix (12 numbers)");
  for (int i = 0; i < 12; ++i) {
    if (!std::isfinite(v[i])) fail(path, where + ": \"P\" is not finite");
    P(i / 4, i % 4) = v[i];
  }
  return P;
}

std::vector<TruthView> read_views(const std::string& path, const cJSON* views,
                                  const std::string& name) {
  std::vector<TruthView> out;
  int i = 0;
  const cJSON* v;
  cJSON_ArrayForEach(v, views) {
    const std::string where = name + "[" + std::to_string(i) + "]";
    if (!cJSON_IsObject(v)) fail(path, where + " is not an object");
    TruthView tv;
    tv.alpha_deg = number(path, v, "alpha_deg", where);
    tv.beta_deg = number(path, v, "beta_deg", where);
    tv.sid_mm = number(path, v, "sid_mm", where);
    const cJSON* setup = cJSON_GetObjectItemCaseSensitive(v, "setup");
    if (setup) {
      if (!cJSON_IsString(setup)) fail(path, where + ": \"setup\" is not a string");
      const std::string s = setup->valuestring;
      if (s == "plate-on-detector") tv.plate_on_detector = true;
      else if (s != "motion") fail(path, where + ": unknown \"setup\" \"" + s + "\"");
    }
    const cJSON* P = cJSON_GetObjectItemCaseSensitive(v, "P");
    if (!P) fail(path, where + ": missing \"P\"");
    tv.P = matrix34(path, P, where);
    tv.f_px = number(path, v, "f_px", where, false);
    tv.u0_px = number(path, v, "u0_px", where, false);
    tv.v0_px = number(path, v, "v0_px", where, false);
    out.push_back(tv);
    ++i;
  }
  return out;
}

}  // namespace

Truth read_truth_json(const std::string& path) {
  {
    std::ifstream in(path, std::ios::binary);
    if (!in) fail(path, "cannot open the truth file (check the path; carm-sim writes truth.json)");
  }
  // Strict JSON (fitter/json): trailing text, NaN, duplicate keys are refused by JSON path.
  JsonLimits limits;
  limits.max_string_bytes = 1u << 16;  // free-text notes of the importers
  json::Tree root;
  try {
    root = parse_strict_json(read_json_text(path, limits), path, limits);
  } catch (const JsonError& e) {
    throw TruthFileError(e.what());
  }
  if (!cJSON_IsObject(root.get())) fail(path, "the top level is not a JSON object");
  // Optional in the file (carm-import-projtable writes neither); when given, they must say so.
  if (const cJSON* f = cJSON_GetObjectItemCaseSensitive(root.get(), "format")) {
    const std::string fs = cJSON_IsString(f) ? f->valuestring : "";
    if (fs.size() < 6 || fs.compare(fs.size() - 6, 6, "-truth") != 0)
      fail(path, "format: \"" + fs + "\" is not a truth file's format (carm-sim writes "
                 "\"carm-sim-truth\"); pass the truth.json written with the dataset");
  }
  if (const cJSON* v = cJSON_GetObjectItemCaseSensitive(root.get(), "version"))
    if (!cJSON_IsNumber(v) || v->valuedouble != 1) {
      // as written: 1.5 is not "1"
      const std::string given = cJSON_IsNumber(v) ? exact_text(v->valuedouble) : "not a number";
      fail(path, "version: " + given +
                     " is not a version this reader knows (1); use the carm-sim of this release");
    }

  Truth t;
  t.path = path;
  const cJSON* carm = cJSON_GetObjectItemCaseSensitive(root.get(), "carm");
  const cJSON* seed = cJSON_GetObjectItemCaseSensitive(carm, "seed");
  if (cJSON_IsNumber(seed)) t.seed = static_cast<long long>(seed->valuedouble);
  const cJSON* views = cJSON_GetObjectItemCaseSensitive(root.get(), "views");
  if (!cJSON_IsArray(views)) fail(path, "missing \"views\" array");
  t.views = read_views(path, views, "views");
  const cJSON* holdout = cJSON_GetObjectItemCaseSensitive(root.get(), "holdout");
  if (holdout) {
    const cJSON* hv = cJSON_GetObjectItemCaseSensitive(holdout, "views");
    if (!cJSON_IsArray(hv)) fail(path, "\"holdout\" has no \"views\" array");
    t.holdout = read_views(path, hv, "holdout.views");
  }
  if (t.views.empty()) fail(path, "\"views\" is empty");
  return t;
}

std::vector<Vec3> truth_lattice(const Truth& truth) {
  std::vector<Ray> rays;
  for (const TruthView& v : truth.views)
    if (!v.plate_on_detector) rays.push_back(central_ray(v.P));
  if (rays.empty()) throw TruthFileError(truth.path + ": no motion view to centre the lattice on");
  return lattice_around(rays_centre(rays));
}

const TruthView* find_truth_view(const Truth& truth, double alpha_deg, double beta_deg,
                                 double sid_mm, double tol) {
  for (const TruthView& v : truth.views)
    if (!v.plate_on_detector && std::fabs(v.alpha_deg - alpha_deg) <= tol &&
        std::fabs(v.beta_deg - beta_deg) <= tol && std::fabs(v.sid_mm - sid_mm) <= tol)
      return &v;
  return nullptr;
}

TruthSummary model_truth_error(const Model& fit, const std::vector<ViewKey>& at,
                               const TrueCamera& P_true, const std::vector<Vec3>& lattice) {
  TruthSummary s;
  for (const ViewKey& k : at) {
    Pose pose;
    if (reference_eval(fit, k.alpha_deg, k.beta_deg, k.sid_mm, &pose) != EvalStatus::Ok) {
      std::ostringstream os;
      os << "the " << model_kind_name(fit.kind) << " model cannot answer at alpha "
         << k.alpha_deg << ", beta " << k.beta_deg << ", SID " << k.sid_mm;
      throw std::runtime_error(os.str());
    }
    const TruthError e = truth_error_px(P_true(k.alpha_deg, k.beta_deg, k.sid_mm), pose.P, lattice);
    s.views.push_back({k.alpha_deg, k.beta_deg, k.sid_mm, e.mean_px, e.max_px});
    s.mean_px += e.mean_px;
    s.max_px = std::max(s.max_px, e.max_px);
    s.worst_view_mean_px = std::max(s.worst_view_mean_px, e.mean_px);
  }
  if (!s.views.empty()) s.mean_px /= static_cast<double>(s.views.size());
  return s;
}

TruthSummary model_truth_error(const Model& fit, const Truth& truth) {
  const std::vector<Vec3> lattice = truth_lattice(truth);
  return model_truth_error(
      fit, fit.domain.views,
      [&truth](double a, double b, double sid) {
        // Calibrated views are the dataset's read-outs, stored exactly: match closely.
        const TruthView* v = find_truth_view(truth, a, b, sid, 1e-6);
        if (!v) {
          std::ostringstream os;
          os << truth.path << ": no truth for the calibrated view alpha " << a << ", beta "
             << b << ", SID " << sid << " (was the truth written with this dataset?)";
          throw std::runtime_error(os.str());
        }
        return v->P;
      },
      lattice);
}

TruthSummary model_holdout_error(const Model& fit, const Truth& truth) {
  std::vector<ViewKey> at;
  std::vector<Mat34> P;
  for (const TruthView& v : truth.holdout) {
    Pose pose;
    // Skip what the model cannot answer, and M1 / per-view answers that borrow another
    // view's principal point: those kinds do not claim to model other orientations.
    if (v.plate_on_detector ||
        reference_eval(fit, v.alpha_deg, v.beta_deg, v.sid_mm, &pose) != EvalStatus::Ok ||
        (pose.flags & kNotCalibratedView))
      continue;
    at.push_back({v.alpha_deg, v.beta_deg, v.sid_mm});
    P.push_back(v.P);
  }
  if (at.empty()) return {};
  return model_truth_error(
      fit, at,
      [&at, &P](double a, double b, double sid) {
        for (std::size_t i = 0; i < at.size(); ++i)
          if (at[i].alpha_deg == a && at[i].beta_deg == b && at[i].sid_mm == sid) return P[i];
        throw std::logic_error("model_holdout_error: lost a held-out view");
      },
      truth_lattice(truth));
}

}  // namespace carm::fit
