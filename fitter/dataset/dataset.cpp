// read_dataset / write_dataset: docs/dataset-format.md. cJSON parses; the writer lays the text
// out by hand so that the file stays diffable (one point per line), with util/json_write.hpp's
// numbers (%.17g: exact round trip) and string literals (cJSON's escaping).
#include "dataset.hpp"

#include <cjson/cJSON.h>

#include <cctype>
#include <cmath>
#include <cstring>
#include <set>
#include <sstream>
#include <string_view>

#include "dataset_json.hpp"
#include "json/json_strict.hpp"
#include "physical_ranges.hpp"
#include "util/decimals.hpp"  // exact_text
#include "util/file_io.hpp"
#include "util/json_write.hpp"  // string_literal

namespace carm::fit {

namespace {

constexpr int kFormatVersion = 1;
constexpr std::size_t kMinViewPoints = 6;   // fewer cannot fix a 3x4 P (11 dof)
constexpr std::size_t kFewViewPoints = 20;  // below this the view is accepted with a warning
constexpr double kMaxAbsId = 2147483647.0;

// The keys of each object of the format; any other key is warned about and its value is
// never parsed (parse_dataset_json).
constexpr const char* kTopKeys[] = {"format", "version",  "image", "phantom",
                                    "device", "dewarped", "views"};
constexpr const char* kImageKeys[] = {"width", "height", "pixel_spacing_mm", "readout"};
constexpr const char* kPhantomKeys[] = {"name", "points"};
constexpr const char* kViewKeys[] = {"alpha_deg", "beta_deg", "sid_mm", "setup",
                                     "image",     "points",   "dewarp"};
constexpr const char* kDewarpKeys[] = {"method", "plate", "plate_image", "degree", "cv_rms_px",
                                       "plate_points"};

template <std::size_t N>
bool one_of(const char* const (&keys)[N], std::string_view key) {
  for (const char* k : keys)
    if (key == k) return true;
  return false;
}

bool is_view_path(const std::string& p) {
  constexpr std::string_view kPrefix = "views[";
  if (p.size() <= kPrefix.size() + 1 || p.compare(0, kPrefix.size(), kPrefix) != 0 ||
      p.back() != ']')
    return false;
  for (std::size_t i = kPrefix.size(); i + 1 < p.size(); ++i)
    if (!std::isdigit(static_cast<unsigned char>(p[i]))) return false;
  return true;
}

// Whether parse_dataset_json keeps the value of `key` in the object at `object_path`.
bool known_key(const std::string& object_path, std::string_view key) {
  if (object_path.empty()) return one_of(kTopKeys, key);
  if (object_path == "image") return one_of(kImageKeys, key);
  if (object_path == "phantom") return one_of(kPhantomKeys, key);
  if (is_view_path(object_path)) return one_of(kViewKeys, key);
  return true;  // not an object of the format: dataset_from_json names it
}

JsonLimits dataset_limits() {
  JsonLimits lim;
  lim.max_file_bytes = kDatasetMaxFileBytes;
  lim.max_string_bytes = kDatasetMaxStringBytes;
  lim.max_depth = kDatasetMaxDepth;
  return lim;
}

// Builds error messages "<file>: <where>: <what>" and collects warnings the same way.
class Reader {
 public:
  explicit Reader(const std::string& path) : path_(path) {}

  [[noreturn]] void fail(const std::string& where, const std::string& what) const {
    throw DatasetError(path_ + ": " + where + ": " + what);
  }
  std::string warning(const std::string& where, const std::string& what) const {
    return path_ + ": " + where + ": " + what;
  }

  const cJSON* member(const cJSON* obj, const char* key, const std::string& where) const {
    const cJSON* item = cJSON_GetObjectItemCaseSensitive(obj, key);
    if (!item) fail(where + "." + key, "missing key \"" + std::string(key) + "\"");
    return item;
  }

  double number(const cJSON* item, const std::string& where) const {
    if (!cJSON_IsNumber(item))
      fail(where, std::string("expected a number, found ") + type_name(item));
    const double v = item->valuedouble;
    if (!std::isfinite(v)) fail(where, "not a finite number");
    return v;
  }

  double number_key(const cJSON* obj, const char* key, const std::string& where) const {
    return number(member(obj, key, where), where + "." + key);
  }

  int integer(const cJSON* item, const std::string& where) const {
    const double v = number(item, where);
    if (v != std::floor(v) || std::fabs(v) > kMaxAbsId)
      fail(where, "expected an integer, found " + exact_text(v));
    return static_cast<int>(v);
  }

  std::string string(const cJSON* item, const std::string& where) const {
    if (!cJSON_IsString(item) || !item->valuestring)
      fail(where, std::string("expected a string, found ") + type_name(item));
    return item->valuestring;
  }

  const cJSON* object(const cJSON* item, const std::string& where) const {
    if (!cJSON_IsObject(item))
      fail(where, std::string("expected an object, found ") + type_name(item));
    return item;
  }

  const cJSON* array(const cJSON* item, const std::string& where) const {
    if (!cJSON_IsArray(item))
      fail(where, std::string("expected an array, found ") + type_name(item));
    return item;
  }

  // Unknown keys are harmless: a newer writer may add some. They become warnings.
  // A key given twice is an error: cJSON would silently use the first one.
  template <std::size_t N>
  void check_keys(const cJSON* obj, const std::string& where, const char* const (&known)[N],
                  std::vector<std::string>* out) const {
    std::set<std::string> seen;
    for (const cJSON* it = obj->child; it; it = it->next) {
      if (it->string && !seen.insert(it->string).second)
        fail(where, std::string("key \"") + it->string + "\" given twice");
      if (!it->string || !one_of(known, it->string))
        out->push_back(warning(
            where, std::string("unknown key \"") + (it->string ? it->string : "") + "\" ignored"));
    }
  }

  static const char* type_name(const cJSON* item) {
    if (!item) return "nothing";
    if (cJSON_IsNumber(item)) return "a number";
    if (cJSON_IsString(item)) return "a string";
    if (cJSON_IsArray(item)) return "an array";
    if (cJSON_IsObject(item)) return "an object";
    if (cJSON_IsBool(item)) return "a boolean";
    if (cJSON_IsNull(item)) return "null";
    return "an invalid value";
  }

 private:
  std::string path_;
};

}  // namespace

std::string read_dataset_text(const std::string& path) {
  try {
    return read_json_text(path, dataset_limits());
  } catch (const JsonError& e) {
    throw DatasetError(e.what());
  }
}

namespace {

std::string index(const std::string& base, std::size_t i) {
  return base + "[" + std::to_string(i) + "]";
}

bool is_integer_id(double v) {
  return std::isfinite(v) && v == std::floor(v) && std::fabs(v) <= kMaxAbsId;
}

// A view point that passes Reader's checks, read without building the error location
// strings: a large dataset has hundreds of thousands of points. false: let the Reader
// find and name what is wrong.
bool plain_view_point(const cJSON* p, ImagePoint* ip) {
  if (!cJSON_IsArray(p)) return false;
  const cJSON* id = p->child;
  const cJSON* u = id ? id->next : nullptr;
  const cJSON* v = u ? u->next : nullptr;
  if (!v || v->next || !cJSON_IsNumber(id) || !cJSON_IsNumber(u) || !cJSON_IsNumber(v) ||
      !is_integer_id(id->valuedouble) || !std::isfinite(u->valuedouble) ||
      !std::isfinite(v->valuedouble))
    return false;
  ip->id = static_cast<int>(id->valuedouble);
  ip->u = u->valuedouble;
  ip->v = v->valuedouble;
  return true;
}

}  // namespace

const char* setup_name(Setup s) {
  return s == Setup::PlateOnDetector ? "plate-on-detector" : "motion";
}

json::Tree parse_dataset_json(std::string text, const std::string& path) {
  try {
    blank_json_spans(text, check_strict_json(text, path, dataset_limits(), known_key));
  } catch (const JsonError& e) {
    throw DatasetError(e.what());
  }
  json::Tree root(cJSON_ParseWithLength(text.data(), text.size()));
  if (!root) throw DatasetError(path + ": out of memory while parsing");  // the text is strict
  return root;
}

Dataset parse_dataset(std::string text, const std::string& path) {
  return dataset_from_json(*parse_dataset_json(std::move(text), path), path);
}

Dataset read_dataset(const std::string& path) {
  return parse_dataset(read_dataset_text(path), path);
}

Dataset dataset_from_json(const cJSON& root, const std::string& path) {
  const Reader rd(path);
  const cJSON* top = rd.object(&root, "top level");

  Dataset d;
  d.path = path;

  const std::string format = rd.string(rd.member(top, "format", "top level"), "format");
  if (format != "carm-dataset")
    rd.fail("format", "expected \"carm-dataset\", found \"" + format + "\"");
  const int version = rd.integer(rd.member(top, "version", "top level"), "version");
  if (version != kFormatVersion)
    rd.fail("version", "version " + std::to_string(version) +
                           " is not supported (this reader knows " +
                           std::to_string(kFormatVersion) + "); use a newer carm");
  rd.check_keys(top, "top level", kTopKeys, &d.warnings);

  const cJSON* image = rd.object(rd.member(top, "image", "top level"), "image");
  d.width = rd.integer(rd.member(image, "width", "image"), "image.width");
  d.height = rd.integer(rd.member(image, "height", "image"), "image.height");
  if (d.width <= 0) rd.fail("image.width", "must be positive, found " + std::to_string(d.width));
  if (d.height <= 0) rd.fail("image.height", "must be positive, found " + std::to_string(d.height));
  if (const cJSON* ps = cJSON_GetObjectItemCaseSensitive(image, "pixel_spacing_mm")) {
    d.pixel_spacing_mm = rd.number(ps, "image.pixel_spacing_mm");
    if (d.pixel_spacing_mm <= 0)
      rd.fail("image.pixel_spacing_mm",
              "must be positive, found " + exact_text(d.pixel_spacing_mm));
  }
  if (const cJSON* ro = cJSON_GetObjectItemCaseSensitive(image, "readout")) {
    const std::string name = rd.string(ro, "image.readout");
    if (!parse_readout(name, &d.readout))
      rd.fail("image.readout", "unknown read-out \"" + name + "\"; expected " +
                                   std::string(kReadoutChoices) +
                                   " (docs/dataset-format.md)");
  }
  rd.check_keys(image, "image", kImageKeys, &d.warnings);

  const cJSON* phantom = rd.object(rd.member(top, "phantom", "top level"), "phantom");
  if (const cJSON* name = cJSON_GetObjectItemCaseSensitive(phantom, "name"))
    d.phantom_name = rd.string(name, "phantom.name");
  const cJSON* ppts = rd.array(rd.member(phantom, "points", "phantom"), "phantom.points");
  std::size_t i = 0;
  for (const cJSON* p = ppts->child; p; p = p->next, ++i) {
    const std::string where = index("phantom.points", i);
    rd.array(p, where);
    if (cJSON_GetArraySize(p) != 4) rd.fail(where, "expected [id, X, Y, Z] (4 numbers)");
    const int id = rd.integer(cJSON_GetArrayItem(p, 0), where + "[0] (id)");
    Eigen::Vector3d X;
    for (int c = 0; c < 3; ++c) {
      X[c] = rd.number(cJSON_GetArrayItem(p, c + 1), index(where, c + 1));
      if (std::fabs(X[c]) > kPhantomMaxAbsMm)
        rd.fail(index(where, c + 1), exact_text(X[c]) + " mm is beyond +-" +
                                         exact_text(kPhantomMaxAbsMm) +
                                         " mm; give the phantom's points in mm");
    }
    if (!d.phantom.emplace(id, X).second)
      rd.fail(where, "duplicate point id " + std::to_string(id));
  }
  if (d.phantom.empty()) rd.fail("phantom.points", "no control points");
  rd.check_keys(phantom, "phantom", kPhantomKeys, &d.warnings);

  if (const cJSON* dev = cJSON_GetObjectItemCaseSensitive(top, "device"))
    d.device = rd.string(dev, "device");
  if (const cJSON* dw = cJSON_GetObjectItemCaseSensitive(top, "dewarped")) {
    if (!cJSON_IsBool(dw)) rd.fail("dewarped", "expected true or false");
    d.dewarped = cJSON_IsTrue(dw);
  }

  const cJSON* views = rd.array(rd.member(top, "views", "top level"), "views");
  std::size_t j = 0;
  for (const cJSON* v = views->child; v; v = v->next, ++j) {
    const std::string where = index("views", j);
    rd.object(v, where);
    DatasetView view;
    view.alpha_deg = rd.number_key(v, "alpha_deg", where);
    view.beta_deg = rd.number_key(v, "beta_deg", where);
    view.sid_mm = rd.number_key(v, "sid_mm", where);
    if (const cJSON* s = cJSON_GetObjectItemCaseSensitive(v, "setup")) {
      const std::string setup = rd.string(s, where + ".setup");
      if (setup == "motion")
        view.setup = Setup::Motion;
      else if (setup == "plate-on-detector")
        view.setup = Setup::PlateOnDetector;
      else
        rd.fail(where + ".setup",
                "expected \"motion\" or \"plate-on-detector\", found \"" + setup + "\"");
    }
    if (const cJSON* im = cJSON_GetObjectItemCaseSensitive(v, "image"))
      view.image = rd.string(im, where + ".image");
    if (const cJSON* dw = cJSON_GetObjectItemCaseSensitive(v, "dewarp")) {
      const std::string at = where + ".dewarp";
      rd.object(dw, at);
      ViewDewarp& w = view.dewarp;
      w.method = rd.string(rd.member(dw, "method", at), at + ".method");
      if (w.method != "plate") rd.fail(at + ".method", "expected \"plate\", found \"" + w.method + "\"");
      w.plate = rd.string(rd.member(dw, "plate", at), at + ".plate");
      w.plate_image = rd.string(rd.member(dw, "plate_image", at), at + ".plate_image");
      w.degree = rd.integer(rd.member(dw, "degree", at), at + ".degree");
      if (w.degree < 2 || w.degree > 12) rd.fail(at + ".degree", "expected 2..12");
      w.cv_rms_px = rd.number_key(dw, "cv_rms_px", at);
      if (!(w.cv_rms_px >= 0)) rd.fail(at + ".cv_rms_px", "expected a residual >= 0 px");
      w.plate_points = rd.integer(rd.member(dw, "plate_points", at), at + ".plate_points");
      if (w.plate_points < 1) rd.fail(at + ".plate_points", "expected a count >= 1");
      rd.check_keys(dw, at, kDewarpKeys, &d.warnings);
    }

    const std::string pw = where + ".points";
    const cJSON* pts = rd.array(rd.member(v, "points", where), pw);
    std::set<int> seen;
    std::size_t k = 0;
    for (const cJSON* p = pts->child; p; p = p->next, ++k) {
      ImagePoint ip;
      if (!plain_view_point(p, &ip)) {  // something is wrong: find it and name it
        const std::string pwk = index(pw, k);
        rd.array(p, pwk);
        if (cJSON_GetArraySize(p) != 3) rd.fail(pwk, "expected [id, u, v] (3 numbers)");
        ip.id = rd.integer(cJSON_GetArrayItem(p, 0), pwk + "[0] (id)");
        ip.u = rd.number(cJSON_GetArrayItem(p, 1), pwk + "[1] (u)");
        ip.v = rd.number(cJSON_GetArrayItem(p, 2), pwk + "[2] (v)");
      }
      if (!d.phantom.count(ip.id))
        rd.fail(index(pw, k),
                "unknown point id " + std::to_string(ip.id) + " (not in phantom.points)");
      if (!seen.insert(ip.id).second)
        rd.fail(index(pw, k), "duplicate point id " + std::to_string(ip.id) + " in this view");
      if (ip.u < -0.5 || ip.u > d.width - 0.5 || ip.v < -0.5 || ip.v > d.height - 0.5)
        rd.fail(index(pw, k), "point (" + exact_text(ip.u) + ", " + exact_text(ip.v) +
                                  ") outside the image: u must be in [-0.5, " +
                                  std::to_string(d.width - 1) + ".5], v in [-0.5, " +
                                  std::to_string(d.height - 1) + ".5]");
      view.points.push_back(ip);
    }
    if (view.points.size() < kMinViewPoints)
      rd.fail(pw, "only " + std::to_string(view.points.size()) + " points; a view needs at least " +
                      std::to_string(kMinViewPoints) + " (drop the view or detect more points)");
    if (view.points.size() < kFewViewPoints)
      d.warnings.push_back(rd.warning(pw, "only " + std::to_string(view.points.size()) +
                                              " points; this view will constrain the fit weakly"));
    rd.check_keys(v, where, kViewKeys, &d.warnings);
    d.views.push_back(std::move(view));
  }
  if (d.views.empty()) rd.fail("views", "no views");
  check_dataset_physics(d);
  return d;
}

namespace {

class Writer {
 public:
  explicit Writer(const std::string& path) : path_(path) {}
  std::string num(double v, const std::string& where) const {
    if (!std::isfinite(v))
      throw DatasetError(path_ + ": " + where + ": not a finite number, cannot write");
    return exact_text(v);
  }

 private:
  std::string path_;
};

}  // namespace

std::string dataset_to_json(const Dataset& d, const std::string& path_for_errors) {
  const Writer w(path_for_errors);
  std::ostringstream o;
  o << "{\n  \"format\": \"carm-dataset\",\n  \"version\": " << kFormatVersion << ",\n";
  o << "  \"image\": {\"width\": " << d.width << ", \"height\": " << d.height;
  if (d.pixel_spacing_mm > 0)
    o << ", \"pixel_spacing_mm\": " << w.num(d.pixel_spacing_mm, "image.pixel_spacing_mm");
  if (d.readout != Readout::Proper) o << ", \"readout\": \"" << readout_name(d.readout) << "\"";
  o << "},\n";
  o << "  \"phantom\": {\"name\": " << json::string_literal(d.phantom_name) << ", \"points\": [";
  std::size_t i = 0;
  for (const auto& [id, X] : d.phantom) {
    const std::string where = index("phantom.points", i);
    o << (i++ ? ",\n" : "\n") << "    [" << id << ", " << w.num(X.x(), where) << ", "
      << w.num(X.y(), where) << ", " << w.num(X.z(), where) << "]";
  }
  o << "]},\n";
  o << "  \"device\": " << json::string_literal(d.device) << ",\n";
  if (d.dewarped) o << "  \"dewarped\": true,\n";
  o << "  \"views\": [";
  for (std::size_t j = 0; j < d.views.size(); ++j) {
    const DatasetView& v = d.views[j];
    const std::string where = index("views", j);
    o << (j ? ",\n" : "\n") << "    {\"alpha_deg\": " << w.num(v.alpha_deg, where + ".alpha_deg")
      << ", \"beta_deg\": " << w.num(v.beta_deg, where + ".beta_deg")
      << ", \"sid_mm\": " << w.num(v.sid_mm, where + ".sid_mm") << ", \"setup\": \""
      << setup_name(v.setup) << "\"";
    if (!v.image.empty()) o << ", \"image\": " << json::string_literal(v.image);
    if (!v.dewarp.method.empty())
      o << ",\n     \"dewarp\": {\"method\": " << json::string_literal(v.dewarp.method)
        << ", \"plate\": " << json::string_literal(v.dewarp.plate)
        << ", \"plate_image\": " << json::string_literal(v.dewarp.plate_image)
        << ", \"degree\": " << v.dewarp.degree
        << ", \"cv_rms_px\": " << w.num(v.dewarp.cv_rms_px, where + ".dewarp.cv_rms_px")
        << ", \"plate_points\": " << v.dewarp.plate_points << "}";
    o << ", \"points\": [";
    for (std::size_t k = 0; k < v.points.size(); ++k) {
      const ImagePoint& p = v.points[k];
      const std::string pw = index(where + ".points", k);
      o << (k ? ",\n" : "\n") << "      [" << p.id << ", " << w.num(p.u, pw) << ", "
        << w.num(p.v, pw) << "]";
    }
    o << "]}";
  }
  o << "]\n}\n";
  return o.str();
}

Dataset in_proper_frame(const Dataset& d) {
  Dataset out = d;
  if (d.readout == Readout::Proper) return out;
  for (DatasetView& v : out.views)
    for (ImagePoint& p : v.points) {
      const Eigen::Vector2d uv = flip_pixel(d.readout, d.width, d.height, {p.u, p.v});
      p.u = uv.x();
      p.v = uv.y();
    }
  out.flipped_from = d.readout;
  out.readout = Readout::Proper;
  return out;
}

void write_dataset(const Dataset& d, const std::string& path) {
  try {
    write_file_atomic(path, dataset_to_json(d, path));  // util/file_io.hpp, through one OutputSet
  } catch (const std::runtime_error& e) {
    throw DatasetError(e.what());
  }
}

}  // namespace carm::fit
