#include "board/beads.hpp"

#include <cjson/cJSON.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <set>
#include <sstream>

#include "board/json_fields.hpp"
#include "util/file_io.hpp"
#include "util/json_write.hpp"

namespace carm::fit {

using namespace phantom_json;

namespace {

using Json = std::unique_ptr<cJSON, decltype(&cJSON_Delete)>;

constexpr double kNodeTolerance = 0.1;     // of the pitch: a bead this close is on the node
constexpr double kOffGridClearance = 0.25;  // of the pitch: an off-grid bead at least this far
constexpr double kSymmetryMatch = 0.1;      // of the pitch: two markers this close coincide

std::string deg(double v) {
  std::ostringstream o;
  o << v << " deg";
  return o.str();
}

// A marker in centred grid coordinates, with its size class (1: larger, -1: smaller,
// 0: the common size, off the grid).
struct MarkerAt {
  Eigen::Vector2d rc;
  int size_class;
};

std::vector<MarkerAt> markers_of(const BeadPhantom& p) {
  const double d0 = plate_bead_diameter(p);
  const Eigen::Vector2d centre(0.5 * (p.grid.rows - 1), 0.5 * (p.grid.cols - 1));
  std::vector<MarkerAt> out;
  for (const Bead& b : p.beads) {
    if (!is_marker(p, b)) continue;
    const Eigen::Vector2d xy = (b.position_mm.head<2>() - p.grid.origin_mm) / p.grid.pitch_mm;
    const int cls = b.diameter_mm >= d0 * kMarkerSizeRatio ? 1 : b.diameter_mm * kMarkerSizeRatio <= d0 ? -1 : 0;
    out.push_back({Eigen::Vector2d(xy.y(), xy.x()) - centre, cls});
  }
  return out;
}

}  // namespace

BeadPhantom builtin_sphere_plate(bool marker) {
  BeadPhantom p;
  p.name = marker ? "sphere-plate-5x5-20mm-marker" : "sphere-plate-5x5-20mm";
  p.layout = BeadLayout::Plate;
  p.grid.rows = p.grid.cols = 5;
  p.grid.pitch_mm = 20;
  p.grid.origin_mm = Eigen::Vector2d(-40, -40);
  p.orientation = marker ? PlateOrientation::Markers : PlateOrientation::Symmetry;
  for (int r = 0; r < 5; ++r)
    for (int c = 0; c < 5; ++c) {
      Bead b;
      b.id = 5 * r + c;
      b.position_mm = Eigen::Vector3d(-40 + 20 * c, -40 + 20 * r, 0);
      b.diameter_mm = marker && r == 0 && c == 1 ? 5.0 : 3.0;
      p.beads.push_back(b);
    }
  return p;
}

std::map<int, Eigen::Vector3d> bead_points(const BeadPhantom& p) {
  std::map<int, Eigen::Vector3d> out;
  for (const Bead& b : p.beads) out[b.id] = b.position_mm;
  return out;
}

bool plate_node_of(const BeadPhantom& p, const Bead& b, int* row, int* col) {
  const Eigen::Vector2d g = (b.position_mm.head<2>() - p.grid.origin_mm) / p.grid.pitch_mm;
  const int c = int(std::lround(g.x())), r = int(std::lround(g.y()));
  if (r < 0 || c < 0 || r >= p.grid.rows || c >= p.grid.cols) return false;
  if ((g - Eigen::Vector2d(c, r)).norm() > kNodeTolerance) return false;
  if (row) *row = r;
  if (col) *col = c;
  return true;
}

double plate_bead_diameter(const BeadPhantom& p) {
  std::map<double, int> count;
  for (const Bead& b : p.beads)
    if (plate_node_of(p, b, nullptr, nullptr)) ++count[b.diameter_mm];
  double best = 0;
  int n = 0;
  for (const auto& [d, k] : count)
    if (k > n) best = d, n = k;
  return best;
}

bool is_marker(const BeadPhantom& p, const Bead& b) {
  if (!plate_node_of(p, b, nullptr, nullptr)) return true;
  const double d0 = plate_bead_diameter(p);
  return b.diameter_mm >= d0 * kMarkerSizeRatio || b.diameter_mm * kMarkerSizeRatio <= d0;
}

std::vector<std::array<int, 4>> grid_symmetries(int rows, int cols) {
  // (row', col') = M (row, col), M row-major {m00, m01, m10, m11}.
  std::vector<std::array<int, 4>> out = {
      {1, 0, 0, 1}, {-1, 0, 0, -1}, {1, 0, 0, -1}, {-1, 0, 0, 1}};
  if (rows == cols) {
    const std::array<int, 4> swaps[4] = {{0, 1, 1, 0}, {0, -1, -1, 0}, {0, 1, -1, 0}, {0, -1, 1, 0}};
    out.insert(out.end(), std::begin(swaps), std::end(swaps));
  }
  return out;
}

void validate_beads(const BeadPhantom& p, const std::string& src) {
  if (p.beads.size() < 4 || p.beads.size() > 100000)
    fail(src, "beads: " + std::to_string(p.beads.size()) + " beads; a phantom needs 4 .. 100000");
  std::set<int> ids;
  for (size_t i = 0; i < p.beads.size(); ++i) {
    const Bead& b = p.beads[i];
    const std::string at = "beads[" + std::to_string(i) + "]";
    if (b.id < 0) fail(src, at + ".id: " + std::to_string(b.id) + " is negative");
    if (!ids.insert(b.id).second) fail(src, at + ".id: " + std::to_string(b.id) + " appears twice");
    if (!b.position_mm.allFinite()) fail(src, at + ": x, y, z must be finite");
    // A bead below 0.2 mm is a file written in metres; above 50 mm it is no bead.
    if (!(b.diameter_mm >= 0.2 && b.diameter_mm <= 50))
      fail(src, at + ".diameter_mm: " + mm(b.diameter_mm) +
                    (b.diameter_mm > 0 && b.diameter_mm < 0.2
                         ? " is below 0.2 mm: the file looks given in metres; give every length "
                           "in millimetres"
                         : " is outside [0.2, 50] mm"));
  }
  for (size_t i = 0; i < p.beads.size(); ++i)
    for (size_t j = i + 1; j < p.beads.size(); ++j) {
      const Bead &a = p.beads[i], &b = p.beads[j];
      if ((a.position_mm - b.position_mm).norm() < 0.5 * (a.diameter_mm + b.diameter_mm))
        fail(src, "beads[" + std::to_string(j) + "]: overlaps beads[" + std::to_string(i) +
                      "] (centres closer than the sum of their radii)");
    }
  const BeadMaterial& m = p.material;
  const std::pair<const char*, double> material[] = {
      {"bead_mu_per_mm", m.bead_mu_per_mm},
      {"substrate_mu_per_mm", m.substrate_mu_per_mm},
      {"substrate_thickness_mm", m.substrate_thickness_mm},
      {"substrate_width_mm", m.substrate_width_mm},
      {"substrate_height_mm", m.substrate_height_mm}};
  for (const auto& [name, v] : material)
    if (!(v >= 0 && std::isfinite(v)))
      fail(src, std::string("material.") + name + ": must be a finite number >= 0");
  if (!std::isfinite(m.substrate_z_mm)) fail(src, "material.substrate_z_mm: must be finite");
  if (p.layout == BeadLayout::Volume) {
    if (std::none_of(p.beads.begin(), p.beads.end(), [](const Bead& b) { return b.anchor; }))
      fail(src, "beads: a volume phantom needs at least one anchor bead (\"anchor\": true), "
                "which labelling starts from");
    return;
  }
  const BeadGrid& g = p.grid;
  if (g.rows < 2 || g.rows > 1000)
    fail(src, "grid.rows: " + std::to_string(g.rows) + " is outside 2..1000");
  if (g.cols < 2 || g.cols > 1000)
    fail(src, "grid.cols: " + std::to_string(g.cols) + " is outside 2..1000");
  if (!(g.pitch_mm >= 1.0 && g.pitch_mm <= 200.0))
    fail(src, "grid.pitch_mm: " + mm(g.pitch_mm) + " is outside [1, 200] mm");
  if (!g.origin_mm.allFinite()) fail(src, "grid.origin_mm: must be finite");
  std::vector<int> on_node(size_t(g.rows) * size_t(g.cols), -1);
  for (size_t i = 0; i < p.beads.size(); ++i) {
    const Bead& b = p.beads[i];
    const std::string at = "beads[" + std::to_string(i) + "]";
    if (!(std::abs(b.position_mm.z()) <= 0.5 * g.pitch_mm))
      fail(src, at + ".z: " + mm(b.position_mm.z()) +
                    " is off the plate's plane (Z = 0) by more than half the pitch");
    if (!(b.diameter_mm < g.pitch_mm))
      fail(src, at + ".diameter_mm: " + mm(b.diameter_mm) + " is not below grid.pitch_mm");
    int r = 0, c = 0;
    if (plate_node_of(p, b, &r, &c)) {
      int& slot = on_node[size_t(r) * g.cols + c];
      if (slot >= 0)
        fail(src, at + ": a second bead on node (row " + std::to_string(r) + ", col " +
                      std::to_string(c) + "), with beads[" + std::to_string(slot) + "]");
      slot = int(i);
      continue;
    }
    // Off the grid: clearly between nodes, or the labeller could not tell it from one.
    const Eigen::Vector2d gx = (b.position_mm.head<2>() - g.origin_mm) / g.pitch_mm;
    const Eigen::Vector2d near(std::round(gx.x()), std::round(gx.y()));
    if ((gx - near).norm() < kOffGridClearance)
      fail(src, at + ": neither on a node (within 0.1 pitch) nor clearly off the grid (0.25 "
                     "pitch from every node)");
  }
  for (int r = 0; r < g.rows; ++r)
    for (int c = 0; c < g.cols; ++c)
      if (on_node[size_t(r) * g.cols + c] < 0)
        fail(src, "beads: no bead on node (row " + std::to_string(r) + ", col " +
                      std::to_string(c) + "); a plate has a bead on every node of its grid");
  const std::vector<MarkerAt> markers = markers_of(p);
  if (p.orientation == PlateOrientation::Symmetry) {
    const PlateHint& h = p.hint;
    if (!std::isfinite(h.x_towards_deg) || !std::isfinite(h.y_towards_deg))
      fail(src, "orientation: x_towards_deg and y_towards_deg must be finite");
    double sep = std::fmod(std::abs(h.x_towards_deg - h.y_towards_deg), 360.0);
    sep = std::min(sep, 360 - sep);
    if (std::abs(sep - 90) > 30)
      fail(src, "orientation: x_towards_deg and y_towards_deg are " + deg(sep) +
                    " apart; the plate's axes are at right angles, so give directions about 90 deg apart");
    return;
  }
  if (markers.empty())
    fail(src, "orientation: \"markers\", but every bead is on a node and of one size; mark the "
              "plate (a bead of another size, or one off the grid) or give \"symmetry\" and a hint");
  for (const auto& M : grid_symmetries(g.rows, g.cols)) {
    if (M == std::array<int, 4>{1, 0, 0, 1}) continue;
    bool invariant = true;
    for (const MarkerAt& a : markers) {
      const Eigen::Vector2d t(M[0] * a.rc.x() + M[1] * a.rc.y(), M[2] * a.rc.x() + M[3] * a.rc.y());
      bool found = false;
      for (const MarkerAt& b : markers)
        found = found || (b.size_class == a.size_class && (b.rc - t).norm() < kSymmetryMatch);
      invariant = invariant && found;
    }
    if (invariant)
      fail(src, "orientation: the markers look the same after a rotation or mirror of the grid, "
                "so they cannot fix its orientation; move or add a marker off the plate's axes "
                "and diagonals");
  }
}

std::string beads_to_json(const BeadPhantom& p) {
  Json root(cJSON_CreateObject(), cJSON_Delete);
  cJSON* o = root.get();
  cJSON_AddStringToObject(o, "format", "carm-beads");
  cJSON_AddNumberToObject(o, "version", 1);
  cJSON_AddStringToObject(o, "name", p.name.c_str());
  cJSON_AddStringToObject(o, "layout", p.layout == BeadLayout::Plate ? "plate" : "volume");
  cJSON* m = cJSON_AddObjectToObject(o, "material");
  cJSON_AddNumberToObject(m, "bead_mu_per_mm", p.material.bead_mu_per_mm);
  cJSON_AddNumberToObject(m, "substrate_mu_per_mm", p.material.substrate_mu_per_mm);
  cJSON_AddNumberToObject(m, "substrate_thickness_mm", p.material.substrate_thickness_mm);
  cJSON_AddNumberToObject(m, "substrate_width_mm", p.material.substrate_width_mm);
  cJSON_AddNumberToObject(m, "substrate_height_mm", p.material.substrate_height_mm);
  cJSON_AddNumberToObject(m, "substrate_z_mm", p.material.substrate_z_mm);
  if (p.layout == BeadLayout::Plate) {
    cJSON* g = cJSON_AddObjectToObject(o, "grid");
    cJSON_AddNumberToObject(g, "rows", p.grid.rows);
    cJSON_AddNumberToObject(g, "cols", p.grid.cols);
    cJSON_AddNumberToObject(g, "pitch_mm", p.grid.pitch_mm);
    cJSON* org = cJSON_AddArrayToObject(g, "origin_mm");
    cJSON_AddItemToArray(org, cJSON_CreateNumber(p.grid.origin_mm.x()));
    cJSON_AddItemToArray(org, cJSON_CreateNumber(p.grid.origin_mm.y()));
    cJSON* r = cJSON_AddObjectToObject(o, "orientation");
    if (p.orientation == PlateOrientation::Markers) {
      cJSON_AddStringToObject(r, "by", "markers");
    } else {
      cJSON_AddStringToObject(r, "by", "symmetry");
      cJSON_AddNumberToObject(r, "x_towards_deg", p.hint.x_towards_deg);
      cJSON_AddNumberToObject(r, "y_towards_deg", p.hint.y_towards_deg);
    }
  }
  cJSON* beads = cJSON_AddArrayToObject(o, "beads");
  for (const Bead& b : p.beads) {
    cJSON* e = cJSON_CreateObject();
    cJSON_AddNumberToObject(e, "id", b.id);
    cJSON_AddNumberToObject(e, "x", b.position_mm.x());
    cJSON_AddNumberToObject(e, "y", b.position_mm.y());
    cJSON_AddNumberToObject(e, "z", b.position_mm.z());
    cJSON_AddNumberToObject(e, "diameter_mm", b.diameter_mm);
    cJSON_AddBoolToObject(e, "anchor", b.anchor);
    cJSON_AddItemToArray(beads, e);
  }
  return json::print(o, "beads_to_json: out of memory");
}

BeadPhantom beads_from_json(const std::string& text, const std::string& src) {
  Json root(parse_phantom(text, src, "carm-beads"), cJSON_Delete);
  const cJSON* o = root.get();
  BeadPhantom p;
  const cJSON* name = cJSON_GetObjectItemCaseSensitive(o, "name");
  if (name && !cJSON_IsString(name)) fail(src, "name: must be a string");
  p.name = name ? name->valuestring : "";
  const std::string layout = phantom_json::text(o, "layout", src, "");
  if (layout != "plate" && layout != "volume") fail(src, "layout: must be \"plate\" or \"volume\"");
  p.layout = layout == "plate" ? BeadLayout::Plate : BeadLayout::Volume;
  if (cJSON_GetObjectItemCaseSensitive(o, "material")) {
    const cJSON* m = object(o, "material", src, "");
    p.material.bead_mu_per_mm = num(m, "bead_mu_per_mm", src, "material.");
    p.material.substrate_mu_per_mm = num(m, "substrate_mu_per_mm", src, "material.");
    p.material.substrate_thickness_mm = num(m, "substrate_thickness_mm", src, "material.");
    p.material.substrate_width_mm = num(m, "substrate_width_mm", src, "material.");
    p.material.substrate_height_mm = num(m, "substrate_height_mm", src, "material.");
    p.material.substrate_z_mm = num(m, "substrate_z_mm", src, "material.");
  }
  if (p.layout == BeadLayout::Plate) {
    const cJSON* g = object(o, "grid", src, "");
    p.grid.rows = whole(g, "rows", src, "grid.");
    p.grid.cols = whole(g, "cols", src, "grid.");
    p.grid.pitch_mm = num(g, "pitch_mm", src, "grid.");
    p.grid.origin_mm = vec2(g, "origin_mm", src, "grid.");
    const cJSON* r = object(o, "orientation", src, "");
    const std::string by = phantom_json::text(r, "by", src, "orientation.");
    if (by == "markers") {
      p.orientation = PlateOrientation::Markers;
    } else if (by == "symmetry") {
      p.orientation = PlateOrientation::Symmetry;
      p.hint.x_towards_deg = num(r, "x_towards_deg", src, "orientation.");
      p.hint.y_towards_deg = num(r, "y_towards_deg", src, "orientation.");
    } else {
      fail(src, "orientation.by: must be \"markers\" or \"symmetry\"");
    }
  } else if (cJSON_GetObjectItemCaseSensitive(o, "grid")) {
    fail(src, "grid: only a plate has a grid (layout is \"volume\")");
  }
  const cJSON* e = nullptr;
  int i = 0;
  cJSON_ArrayForEach(e, array(o, "beads", src, "")) {
    const std::string at = "beads[" + std::to_string(i++) + "].";
    if (!cJSON_IsObject(e)) fail(src, at.substr(0, at.size() - 1) + ": must be an object");
    Bead b;
    b.id = whole(e, "id", src, at);
    b.position_mm = Eigen::Vector3d(num(e, "x", src, at), num(e, "y", src, at), num(e, "z", src, at));
    b.diameter_mm = num(e, "diameter_mm", src, at);
    b.anchor = cJSON_GetObjectItemCaseSensitive(e, "anchor") && boolean(e, "anchor", src, at);
    p.beads.push_back(b);
  }
  validate_beads(p, src);
  return p;
}

BeadPhantom read_beads(const std::string& path) {
  return beads_from_json(read_phantom_text(path), path);
}

void write_beads(const BeadPhantom& p, const std::string& path) {
  validate_beads(p, path);
  try {
    write_file_atomic(path, beads_to_json(p));  // util/file_io.hpp, through one OutputSet
  } catch (const std::runtime_error& e) {
    throw BoardError(e.what());
  }
}

Phantom read_phantom(const std::string& path) {
  const std::string text = read_phantom_text(path);
  // The format decides the reader. Text that is not JSON gets the strict reader's message.
  Json root(cJSON_ParseWithLength(text.data(), text.size()), cJSON_Delete);
  if (!root || !cJSON_IsObject(root.get())) return board_from_json(text, path);
  const cJSON* fmt = cJSON_GetObjectItemCaseSensitive(root.get(), "format");
  const std::string f = fmt && cJSON_IsString(fmt) ? fmt->valuestring : "";
  if (f == "carm-beads") return beads_from_json(text, path);
  if (f == "carm-board") return board_from_json(text, path);
  fail(path, "format: must be \"carm-board\" (a wire board) or \"carm-beads\" (a bead phantom)");
}

}  // namespace carm::fit
