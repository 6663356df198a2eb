#include "board/dewarp_plate.hpp"

#include <cjson/cJSON.h>

#include <cmath>
#include <cstdio>
#include <memory>
#include <set>

#include "board/json_fields.hpp"
#include "geometry/geometry.hpp"  // kPi
#include "util/json_write.hpp"

namespace carm::fit {

namespace {

constexpr const char* kFormat = "carm-dewarp-plate";
constexpr int kMaxHoles = 200000;

}  // namespace

Eigen::Vector2d lattice_position(LatticeKind kind, double pitch_mm, int i, int j) {
  if (kind == LatticeKind::Square) return pitch_mm * Eigen::Vector2d(i, j);
  return pitch_mm * Eigen::Vector2d(i + 0.5 * j, 0.5 * std::sqrt(3.0) * j);
}

std::vector<PlateHole> plate_holes(const DewarpPlate& p) {
  std::vector<PlateHole> out;
  const double row = p.lattice == LatticeKind::Square ? p.pitch_mm : p.pitch_mm * std::sqrt(3.0) / 2;
  const int nj = int(std::floor(p.radius_mm / row)) + 1;
  const int ni = int(std::floor(p.radius_mm / p.pitch_mm)) + nj + 1;
  for (int j = -nj; j <= nj; ++j)
    for (int i = -ni; i <= ni; ++i) {
      const Eigen::Vector2d x = lattice_position(p.lattice, p.pitch_mm, i, j);
      if (x.norm() <= p.radius_mm) out.push_back({i, j, x});
    }
  return out;
}

void validate_dewarp_plate(const DewarpPlate& p, const std::string& src) {
  using phantom_json::mm;
  auto fail = [&](const std::string& what) { phantom_json::fail(src, what); };
  if (!(p.pitch_mm >= 0.5 && p.pitch_mm <= 100))
    fail("pitch_mm: " + mm(p.pitch_mm) + " is outside 0.5..100 mm");
  if (!(p.hole_diameter_mm > 0 && p.hole_diameter_mm <= 0.8 * p.pitch_mm))
    fail("hole_diameter_mm: " + mm(p.hole_diameter_mm) +
         " must be above 0 and at most 0.8 of pitch_mm (the holes must stay apart)");
  if (!(p.radius_mm >= 2 * p.pitch_mm && p.radius_mm <= 1000))
    fail("radius_mm: " + mm(p.radius_mm) + " must be 2 pitches .. 1000 mm");
  if (!(p.thickness_mm > 0 && p.thickness_mm <= 50))
    fail("thickness_mm: " + mm(p.thickness_mm) + " is outside (0, 50] mm");
  if (!(p.mu_per_mm > 0 && p.mu_per_mm <= 100))
    fail("mu_per_mm: " + std::to_string(p.mu_per_mm) + " is outside (0, 100] per mm");
  const double row = p.lattice == LatticeKind::Square ? p.pitch_mm : p.pitch_mm * std::sqrt(3.0) / 2;
  const double holes = kPi * p.radius_mm * p.radius_mm / (p.pitch_mm * row);
  if (holes > kMaxHoles)
    fail("radius_mm / pitch_mm: about " + std::to_string(long(holes)) + " holes, more than " +
         std::to_string(kMaxHoles));
}

DewarpPlate dewarp_plate_from_json(const std::string& text, const std::string& src) {
  using namespace phantom_json;
  std::unique_ptr<cJSON, decltype(&cJSON_Delete)> root(parse_phantom(text, src, kFormat),
                                                        cJSON_Delete);
  const cJSON* o = root.get();
  static const std::set<std::string> known = {"format", "version", "name", "lattice", "pitch_mm",
                                              "hole_diameter_mm", "radius_mm", "thickness_mm",
                                              "mu_per_mm", "features"};
  for (const cJSON* c = o->child; c; c = c->next)
    if (!known.count(c->string))
      fail(src, std::string(c->string) +
                    ": unknown key (docs/board.md, \"The dewarp plate\", lists the keys)");
  DewarpPlate p;
  p.name = cJSON_GetObjectItemCaseSensitive(o, "name") ? phantom_json::text(o, "name", src, "") : "";
  const std::string lattice = phantom_json::text(o, "lattice", src, "");
  if (lattice == "hexagonal")
    p.lattice = LatticeKind::Hexagonal;
  else if (lattice == "square")
    p.lattice = LatticeKind::Square;
  else
    fail(src, "lattice: \"" + lattice + "\" is not \"hexagonal\" or \"square\"");
  p.pitch_mm = num(o, "pitch_mm", src, "");
  p.hole_diameter_mm = num(o, "hole_diameter_mm", src, "");
  p.radius_mm = num(o, "radius_mm", src, "");
  p.thickness_mm = num(o, "thickness_mm", src, "");
  p.mu_per_mm = num(o, "mu_per_mm", src, "");
  const std::string features = phantom_json::text(o, "features", src, "");
  if (features != "holes" && features != "beads")
    fail(src, "features: \"" + features + "\" is not \"holes\" or \"beads\"");
  p.beads = features == "beads";
  validate_dewarp_plate(p, src);
  return p;
}

DewarpPlate read_dewarp_plate(const std::string& path) {
  return dewarp_plate_from_json(phantom_json::read_phantom_text(path), path);
}

std::string dewarp_plate_to_json(const DewarpPlate& p) {
  validate_dewarp_plate(p, "dewarp plate");
  json::Tree o = json::new_object();
  cJSON_AddStringToObject(o.get(), "format", kFormat);
  cJSON_AddNumberToObject(o.get(), "version", 1);
  cJSON_AddStringToObject(o.get(), "name", p.name.c_str());
  cJSON_AddStringToObject(o.get(), "lattice", p.lattice == LatticeKind::Square ? "square" : "hexagonal");
  json::add_exact(o.get(), "pitch_mm", p.pitch_mm);
  json::add_exact(o.get(), "hole_diameter_mm", p.hole_diameter_mm);
  json::add_exact(o.get(), "radius_mm", p.radius_mm);
  json::add_exact(o.get(), "thickness_mm", p.thickness_mm);
  json::add_exact(o.get(), "mu_per_mm", p.mu_per_mm);
  cJSON_AddStringToObject(o.get(), "features", p.beads ? "beads" : "holes");
  return json::print(o.get(), "dewarp plate: out of memory");
}

}  // namespace carm::fit
