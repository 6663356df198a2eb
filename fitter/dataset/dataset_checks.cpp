// check_dataset_physics: what can be judged from the file alone, before any fit: the
// physical ranges of physical_ranges.hpp, angles in 0..360 or in radians, a phantom in
// metres, every view at one pose, views given twice, and the limits of the blob the fit will
// be written to. The fit-side checks (image motion, focal length) are in fitter/init/input_checks.*.
#include <algorithm>
#include <cmath>
#include <map>
#include <set>
#include <tuple>

#include "dataset.hpp"
#include "physical_ranges.hpp"
#include "util/blob_limits.hpp"
#include "util/decimals.hpp"
#include "util/utf8.hpp"

namespace carm::fit {

namespace {

// A number for a message: short, but exact enough to find it in the file.
std::string num(double v) {
  return significant(v, 10);
}

std::string view_field(std::size_t j, const char* key) {
  return "views[" + std::to_string(j) + "]." + key;
}

// "views[2].alpha_deg, views[5].alpha_deg and 7 more": the fields of a warning.
std::string field_list(const std::vector<std::size_t>& views, const char* key) {
  constexpr std::size_t kShown = 4;
  std::string out;
  for (std::size_t i = 0; i < views.size() && i < kShown; ++i)
    out += (i ? ", " : "") + view_field(views[i], key);
  if (views.size() > kShown) out += " and " + std::to_string(views.size() - kShown) + " more";
  return out;
}

class Checker {
 public:
  explicit Checker(Dataset& d) : d_(d) {}

  void run() {
    limits();
    pixel_pitch();
    sids();
    unwrap(&DatasetView::alpha_deg, "alpha_deg");
    unwrap(&DatasetView::beta_deg, "beta_deg");
    angle_ranges();
    radians();
    one_pose();
    phantom_extent();
    duplicate_views();
  }

 private:
  [[noreturn]] void fail(const std::string& where, const std::string& what) const {
    throw DatasetError(d_.path + ": " + where + ": " + what);
  }
  void warn(const std::string& where, const std::string& what) {
    d_.warnings.push_back(d_.path + ": " + where + ": " + what);
  }

  // The blob's META strings and view count: refused here, not after the fit.
  void limits() const {
    const auto string = [&](const std::string& s, const char* field) {
      if (s.size() > kBlobMaxStringBytes)
        fail(field, std::to_string(s.size()) + " bytes, above the blob's limit of " +
                        std::to_string(kBlobMaxStringBytes) +
                        " bytes (kBlobMaxStringBytes); shorten it");
      if (!valid_utf8(s)) fail(field, "not valid UTF-8; save the file as UTF-8");
      if (s.find('\0') != std::string::npos) fail(field, "holds a NUL character; remove it");
    };
    for (const auto& [side, field] :
         {std::pair<int, const char*>{d_.width, "image.width"}, {d_.height, "image.height"}})
      if (side > kBlobMaxImageSide)
        fail(field, std::to_string(side) + " px, above the blob's limit of " +
                        std::to_string(kBlobMaxImageSide) + " px; give the image size in px");
    string(d_.device, "device");
    string(d_.phantom_name, "phantom.name");
    if (d_.views.size() > kBlobMaxViews)
      fail("views", std::to_string(d_.views.size()) + " views, above the blob's limit of " +
                        std::to_string(kBlobMaxViews) +
                        " (kBlobMaxViews); split the dataset or drop views");
  }

  // " (in cm? that is 1000 mm)": the units that would bring `v` into [lo, hi] mm.
  static std::string unit_hint(double v, double lo, double hi) {
    static const struct {
      const char* unit;
      double to_mm;
    } kUnits[] = {
        {"cm", 10}, {"m", 1000}, {"inches", 25.4}, {"micrometres", 1e-3}, {"0.1 mm", 0.1}};
    std::string out;
    for (const auto& u : kUnits) {
      const double mm = v * u.to_mm;
      if (mm >= lo && mm <= hi)
        out += std::string(out.empty() ? "" : "; or ") + "in " + u.unit + "? that is " + num(mm) +
               " mm";
    }
    return out.empty() ? "" : " (" + out + ")";
  }

  void pixel_pitch() const {
    const double p = d_.pixel_spacing_mm;
    if (p == 0) return;  // not given
    if (!(p >= kPixelPitchMinMm && p <= kPixelPitchMaxMm))
      fail("image.pixel_spacing_mm", num(p) + " mm is outside [" + num(kPixelPitchMinMm) + ", " +
                                         num(kPixelPitchMaxMm) + "] mm" +
                                         unit_hint(p, kPixelPitchMinMm, kPixelPitchMaxMm) +
                                         "; give the detector pixel pitch in mm");
  }

  void sids() const {
    for (std::size_t j = 0; j < d_.views.size(); ++j) {
      const double s = d_.views[j].sid_mm;
      if (!(s >= kSidMinMm && s <= kSidMaxMm))
        fail(view_field(j, "sid_mm"),
             num(s) + " mm is outside [" + num(kSidMinMm) + ", " + num(kSidMaxMm) + "] mm" +
                 unit_hint(s, kSidMinMm, kSidMaxMm) + "; give the SID in mm");
    }
  }

  // Every angle in [0, 360), some above 185, and the set spans no more once unwrapped (350
  // and 10 are 20 deg apart, not 340; 300..350 stays 50 wide): the console counts 0..360.
  // Unwrapped to (-180, 180] so that the model's domain is the C-arm's (else it becomes
  // 0..350). A sweep that would be cut in two (28..223) is left as it is, and the range
  // check names it.
  void unwrap(double DatasetView::* angle, const char* key) {
    bool all_in = !d_.views.empty(), some_above = false;
    double lo = HUGE_VAL, hi = -HUGE_VAL, ulo = HUGE_VAL, uhi = -HUGE_VAL;
    for (const DatasetView& v : d_.views) {
      const double a = v.*angle, u = a > 180 ? a - 360 : a;
      all_in = all_in && a >= 0 && a < 360;
      some_above = some_above || a > kWrappedAboveDeg;
      lo = std::min(lo, a), hi = std::max(hi, a), ulo = std::min(ulo, u), uhi = std::max(uhi, u);
    }
    if (!all_in || !some_above) return;
    if (uhi - ulo > hi - lo) {
      cut_.insert(key);
      return;
    }
    std::vector<std::size_t> changed;
    std::string example;
    for (std::size_t j = 0; j < d_.views.size(); ++j) {
      double& a = d_.views[j].*angle;
      if (a > 180) {
        if (changed.empty()) example = num(a) + " -> " + num(a - 360);
        unwrapped_[{j, key}] = a;
        a -= 360;
        changed.push_back(j);
      }
    }
    warn(field_list(changed, key), std::string(key) +
                                       " given in 0..360; unwrapped to (-180, 180] (" + example +
                                       "); give signed angles to silence this");
  }

  void angle_ranges() const {
    for (std::size_t j = 0; j < d_.views.size(); ++j) {
      range(j, "alpha_deg", d_.views[j].alpha_deg, kAlphaMaxAbsDeg, "primary angle (LAO positive)");
      range(j, "beta_deg", d_.views[j].beta_deg, kBetaMaxAbsDeg, "secondary angle (CRA positive)");
    }
  }

  void range(std::size_t j, const char* key, double a, double max_abs, const char* what) const {
    if (std::fabs(a) <= max_abs) return;
    const auto it = unwrapped_.find({j, key});
    const std::string given =
        it == unwrapped_.end() ? num(a) : num(it->second) + " (unwrapped to " + num(a) + ")";
    const bool cut = cut_.count(key) != 0;  // 0..360, not unwrapped
    fail(view_field(j, key),
         given + " deg is outside the C-arm's range [" + num(-max_abs) + ", " + num(max_abs) + "]" +
             (cut ? " (the angles are in 0..360 but do not unwrap into one sweep)" : "") +
             "; give the " + what + " in degrees");
  }

  // Motion views only: a plate-on-detector view's angles do not move its image, so they
  // say nothing about the units (a plate series near (0, 0) is fine).
  void radians() const {
    double max_abs = 0, a_lo = HUGE_VAL, a_hi = -HUGE_VAL, b_lo = HUGE_VAL, b_hi = -HUGE_VAL;
    std::string largest;
    for (std::size_t j = 0; j < d_.views.size(); ++j) {
      const DatasetView& v = d_.views[j];
      if (v.setup != Setup::Motion) continue;
      for (const auto& [key, a] :
           {std::pair<const char*, double>{"alpha_deg", v.alpha_deg}, {"beta_deg", v.beta_deg}})
        if (std::fabs(a) > max_abs)
          max_abs = std::fabs(a), largest = view_field(j, key) + " = " + num(a);
      a_lo = std::min(a_lo, v.alpha_deg), a_hi = std::max(a_hi, v.alpha_deg);
      b_lo = std::min(b_lo, v.beta_deg), b_hi = std::max(b_hi, v.beta_deg);
    }
    const double spread = std::max(a_hi - a_lo, b_hi - b_lo);
    if (max_abs > 0 && max_abs <= kRadiansMaxAbs && spread >= kRadiansMinSpread)
      fail("views", "every motion view's alpha_deg and beta_deg is within +-" + num(kRadiansMaxAbs) +
                        " (the largest is " + largest +
                        "): looks like radians; give degrees (multiply by 57.2958)");
  }

  // Every motion view at one (alpha, beta), two of them at one SID too: the console's angles
  // were probably not recorded (a focal series of motion views at several SIDs is fine).
  void one_pose() const {
    std::vector<std::size_t> motion;
    for (std::size_t j = 0; j < d_.views.size(); ++j)
      if (d_.views[j].setup == Setup::Motion) motion.push_back(j);
    if (motion.size() < 2) return;
    const DatasetView& first = d_.views[motion[0]];
    std::map<double, std::size_t> by_sid;
    std::size_t a = 0, b = 0;
    for (std::size_t j : motion) {
      const DatasetView& v = d_.views[j];
      if (v.alpha_deg != first.alpha_deg || v.beta_deg != first.beta_deg) return;
      const auto [it, fresh] = by_sid.emplace(v.sid_mm, j);
      if (!fresh && a == b) a = it->second, b = j;
    }
    if (a == b) return;
    fail("views", "all " + std::to_string(motion.size()) + " motion views are at alpha " +
                      num(first.alpha_deg) + ", beta " + num(first.beta_deg) + " (views[" +
                      std::to_string(a) + "] and views[" + std::to_string(b) +
                      "] also share the SID): every motion view has the same angles; were the "
                      "angles recorded?");
  }

  void phantom_extent() const {
    if (d_.phantom.empty()) return;
    Eigen::Vector3d lo = d_.phantom.begin()->second, hi = lo;
    for (const auto& [id, X] : d_.phantom) {
      for (int c = 0; c < 3; ++c)
        if (!(std::fabs(X[c]) <= kPhantomMaxAbsMm))
          fail("phantom.points (id " + std::to_string(id) + ")",
               "coordinate " + num(X[c]) + " mm is beyond +-" + num(kPhantomMaxAbsMm) +
                   " mm; give the phantom's points in mm");
      lo = lo.cwiseMin(X), hi = hi.cwiseMax(X);
    }
    const double extent = (hi - lo).maxCoeff();
    if (extent < kPhantomMinExtentMm ||
        (extent < kMetresMaxExtent && d_.phantom.size() > kMetresMinPoints))
      fail("phantom.points", "the " + std::to_string(d_.phantom.size()) + " points span only " +
                                 num(extent) +
                                 " mm (the largest side of their box): phantom in metres? give "
                                 "mm (or the points coincide)");
  }

  void duplicate_views() {
    // Same setup, angles, SID and point count first; then the points themselves.
    std::map<std::tuple<int, double, double, double, std::size_t>, std::vector<std::size_t>> seen;
    for (std::size_t j = 0; j < d_.views.size(); ++j) {
      const DatasetView& v = d_.views[j];
      if (v.points.empty()) continue;
      auto& same =
          seen[{static_cast<int>(v.setup), v.alpha_deg, v.beta_deg, v.sid_mm, v.points.size()}];
      for (std::size_t i : same)
        if (same_points(d_.views[i], v)) {
          warn("views[" + std::to_string(j) + "]",
               "the same view as views[" + std::to_string(i) +
                   "] (setup, angles, SID and every point); a view given twice counts twice in "
                   "the fit; drop one");
          break;
        }
      same.push_back(j);
    }
  }

  static bool same_points(const DatasetView& a, const DatasetView& b) {
    for (std::size_t k = 0; k < a.points.size(); ++k)
      if (a.points[k].id != b.points[k].id || a.points[k].u != b.points[k].u ||
          a.points[k].v != b.points[k].v)
        return false;
    return true;
  }

  Dataset& d_;
  std::set<std::string> cut_;  // angle keys in 0..360 above 185 that unwrapping would cut
  std::map<std::pair<std::size_t, std::string>, double> unwrapped_;  // (view, key) -> as given
};

}  // namespace

void check_dataset_physics(Dataset& d) {
  Checker(d).run();
}

}  // namespace carm::fit
