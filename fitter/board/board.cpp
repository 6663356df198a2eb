#include "board/board.hpp"

#include "board/json_fields.hpp"
#include "util/file_io.hpp"

#include <cjson/cJSON.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <memory>
#include <sstream>

namespace carm::fit {

using namespace phantom_json;

namespace {

// Found by search_cell_code(26, 26, {{4, 1}, {5, 3}}, seed 2008, 3000000 flips); the
// property is re-checked exhaustively by tests/detect/board_test.cpp.
constexpr int kDefaultCodeSeed = 2008;
const char* const kDefaultCode[26] = {
    "11001011110101011011000001", "11000101011100000000000100", "10011011101111101001011111",
    "01101011110000011101101001", "00101100010100011110101000", "00101001111100100110110000",
    "10101101110100010000111100", "00011011000100110011110100", "01101100100010000000000010",
    "00000110111011011101100101", "10100000101011111001000001", "11100100100110110100111010",
    "10011100011010001011000101", "00000010111111010100000000", "01111100101100110111100100",
    "00100011100000000000011101", "01010111110001101101111001", "10011010101111000001001101",
    "10100101100110101001111000", "00010100110111001011101100", "01011000000100001010100111",
    "01111101011010110001011000", "10000011110000100011111000", "10010001010111010001101010",
    "11100111010101101001100010", "11001111011011111000111010"};

using Json = std::unique_ptr<cJSON, decltype(&cJSON_Delete)>;

cJSON* arr2(const Eigen::Vector2d& v) {
  cJSON* a = cJSON_CreateArray();
  cJSON_AddItemToArray(a, cJSON_CreateNumber(v.x()));
  cJSON_AddItemToArray(a, cJSON_CreateNumber(v.y()));
  return a;
}

}  // namespace

void derive_regular_board(Board* b, double wire_width_mm, double centre_dot_mm) {
  const BoardGrid& g = b->grid;
  b->wires.clear();
  b->dots.clear();
  b->points.clear();
  for (int r = 0; r < g.rows; ++r)  // wires along X, one per row of crossings
    b->wires.push_back({b->crossing(r, 0), b->crossing(r, g.cols - 1), wire_width_mm});
  for (int c = 0; c < g.cols; ++c)  // wires along Y
    b->wires.push_back({b->crossing(0, c), b->crossing(g.rows - 1, c), wire_width_mm});
  for (int r = 0; r < g.rows; ++r)
    for (int c = 0; c < g.cols; ++c) {
      const Eigen::Vector2d x = b->crossing(r, c);
      b->points[b->id(r, c)] = Eigen::Vector3d(x.x(), x.y(), 0.0);
    }
  if (centre_dot_mm > 0 && g.rows % 2 == 1 && g.cols % 2 == 1)
    b->dots.push_back({b->crossing(g.rows / 2, g.cols / 2), centre_dot_mm});
  for (int r = 0; r < b->code.rows; ++r)
    for (int c = 0; c < b->code.cols; ++c)
      if (b->code.at(r, c)) b->dots.push_back({b->cell_centre(r, c), b->code_dot_diameter_mm});
}

Board default_board() {
  Board b;
  b.code.rows = 26;
  b.code.cols = 26;
  b.code.bits.resize(26 * 26);
  for (int r = 0; r < 26; ++r)
    for (int c = 0; c < 26; ++c) b.code.bits[size_t(r) * 26 + c] = kDefaultCode[r][c] == '1';
  b.code_seed = kDefaultCodeSeed;
  derive_regular_board(&b, 1.0, 3.0);
  return b;
}

void validate_board(const Board& b, const std::string& source) {
  const BoardGrid& g = b.grid;
  if (g.rows < 2 || g.rows > 1000)
    fail(source, "grid.rows: " + std::to_string(g.rows) + " is outside 2..1000");
  if (g.cols < 2 || g.cols > 1000)
    fail(source, "grid.cols: " + std::to_string(g.cols) + " is outside 2..1000");
  // Lengths are millimetres. A pitch below 1 mm is a board written in metres (or a grid no
  // detector resolves); above 200 mm no two crossings fit on a detector.
  if (!(g.pitch_mm >= 1.0 && g.pitch_mm <= 200.0))
    fail(source, "grid.pitch_mm: " + mm(g.pitch_mm) +
                     (g.pitch_mm > 0 && g.pitch_mm < 1.0
                          ? " is below 1 mm: the board looks given in metres; give every "
                            "length in millimetres"
                          : " is outside [1, 200] mm"));
  if (!g.origin_mm.allFinite()) fail(source, "grid.origin_mm: must be finite");
  // The outline is centred at the origin and must hold every crossing.
  const double x0 = g.origin_mm.x(), x1 = x0 + (g.cols - 1) * g.pitch_mm;
  const double y0 = g.origin_mm.y(), y1 = y0 + (g.rows - 1) * g.pitch_mm;
  const double tol = 1e-6;
  if (!(std::isfinite(b.width_mm) && std::max(std::abs(x0), std::abs(x1)) <= b.width_mm / 2 + tol))
    fail(source, "width_mm: " + mm(b.width_mm) + " does not hold the crossings, which reach x = " +
                     mm(x0) + " .. " + mm(x1) + " (the outline is centred at the origin)");
  if (!(std::isfinite(b.height_mm) && std::max(std::abs(y0), std::abs(y1)) <= b.height_mm / 2 + tol))
    fail(source, "height_mm: " + mm(b.height_mm) + " does not hold the crossings, which reach y = " +
                     mm(y0) + " .. " + mm(y1) + " (the outline is centred at the origin)");
  if (b.code.rows != g.rows - 1 || b.code.cols != g.cols - 1 ||
      b.code.bits.size() != size_t(b.code.rows) * size_t(b.code.cols))
    fail(source, "code: must have (grid.rows - 1) rows of (grid.cols - 1) cells");
  if (!(b.code_dot_diameter_mm > 0 && b.code_dot_diameter_mm < g.pitch_mm))
    fail(source, "code.dot_diameter_mm: " + mm(b.code_dot_diameter_mm) +
                     " must be above 0 and below grid.pitch_mm");
  if (b.points.size() != size_t(g.rows) * size_t(g.cols))
    fail(source, "points: must list every crossing (grid.rows x grid.cols = " +
                     std::to_string(g.rows * g.cols) + "), not " + std::to_string(b.points.size()));
  for (int r = 0; r < g.rows; ++r)
    for (int c = 0; c < g.cols; ++c) {
      auto it = b.points.find(b.id(r, c));
      const Eigen::Vector2d x = b.crossing(r, c);
      // Z may be a measured offset (docs/board.md), bounded: the board is planar.
      if (it == b.points.end() || !((it->second.head<2>() - x).norm() <= 1e-6) ||
          !(std::abs(it->second.z()) <= g.pitch_mm))
        fail(source, "points: id " + std::to_string(b.id(r, c)) +
                         " is missing or is not at crossing (row " + std::to_string(r) + ", col " +
                         std::to_string(c) + ")");
    }
  for (int r = 0; r < b.code.rows; ++r)
    for (int c = 0; c < b.code.cols; ++c) {
      if (!b.code.at(r, c)) continue;
      bool found = false;
      for (const BoardDot& d : b.dots)
        found = found || (d.centre - b.cell_centre(r, c)).norm() < 0.05 * g.pitch_mm;
      if (!found)
        fail(source, "code cell (" + std::to_string(r) + ", " + std::to_string(c) +
                         ") is 1 but no dot lies at its centre");
    }
  for (size_t i = 0; i < b.wires.size(); ++i) {
    const BoardWire& w = b.wires[i];
    const std::string at = "wires[" + std::to_string(i) + "]";
    if (!(w.width_mm > 0 && w.width_mm < g.pitch_mm))
      fail(source, at + ".width_mm: " + mm(w.width_mm) + " must be above 0 and below " +
                       "grid.pitch_mm (" + mm(g.pitch_mm) + "), or the wires merge");
    if (!((w.b - w.a).norm() > 0)) fail(source, at + ": a and b are one point: a wire of length 0");
  }
  for (size_t i = 0; i < b.dots.size(); ++i)
    if (!(b.dots[i].diameter_mm > 0 && b.dots[i].diameter_mm < g.pitch_mm))
      fail(source, "dots[" + std::to_string(i) + "].diameter_mm: " + mm(b.dots[i].diameter_mm) +
                       " must be above 0 and below grid.pitch_mm (" + mm(g.pitch_mm) + ")");
  const BoardMaterial& m = b.material;
  const std::pair<const char*, double> material[] = {
      {"wire_mu_per_mm", m.wire_mu_per_mm},     {"dot_mu_per_mm", m.dot_mu_per_mm},
      {"dot_thickness_mm", m.dot_thickness_mm}, {"substrate_mu_per_mm", m.substrate_mu_per_mm},
      {"substrate_thickness_mm", m.substrate_thickness_mm}};
  for (const auto& [name, v] : material)
    if (!(v >= 0 && std::isfinite(v)))
      fail(source, std::string("material.") + name + ": must be a finite number >= 0");
}

std::string board_to_json(const Board& b) {
  Json root(cJSON_CreateObject(), cJSON_Delete);
  cJSON* o = root.get();
  cJSON_AddStringToObject(o, "format", "carm-board");
  cJSON_AddNumberToObject(o, "version", 1);
  cJSON_AddStringToObject(o, "name", b.name.c_str());
  cJSON_AddNumberToObject(o, "width_mm", b.width_mm);
  cJSON_AddNumberToObject(o, "height_mm", b.height_mm);
  cJSON* g = cJSON_AddObjectToObject(o, "grid");
  cJSON_AddNumberToObject(g, "rows", b.grid.rows);
  cJSON_AddNumberToObject(g, "cols", b.grid.cols);
  cJSON_AddNumberToObject(g, "pitch_mm", b.grid.pitch_mm);
  cJSON_AddItemToObject(g, "origin_mm", arr2(b.grid.origin_mm));
  cJSON_AddNumberToObject(g, "first_id", b.grid.first_id);
  cJSON* m = cJSON_AddObjectToObject(o, "material");
  cJSON_AddNumberToObject(m, "wire_mu_per_mm", b.material.wire_mu_per_mm);
  cJSON_AddNumberToObject(m, "dot_mu_per_mm", b.material.dot_mu_per_mm);
  cJSON_AddNumberToObject(m, "dot_thickness_mm", b.material.dot_thickness_mm);
  cJSON_AddNumberToObject(m, "substrate_mu_per_mm", b.material.substrate_mu_per_mm);
  cJSON_AddNumberToObject(m, "substrate_thickness_mm", b.material.substrate_thickness_mm);
  cJSON* code = cJSON_AddObjectToObject(o, "code");
  cJSON_AddNumberToObject(code, "rows", b.code.rows);
  cJSON_AddNumberToObject(code, "cols", b.code.cols);
  cJSON_AddNumberToObject(code, "dot_diameter_mm", b.code_dot_diameter_mm);
  cJSON_AddNumberToObject(code, "seed", b.code_seed);
  cJSON* cells = cJSON_AddArrayToObject(code, "cells");
  for (int r = 0; r < b.code.rows; ++r) {
    std::string row;
    for (int c = 0; c < b.code.cols; ++c) row += b.code.at(r, c) ? '1' : '0';
    cJSON_AddItemToArray(cells, cJSON_CreateString(row.c_str()));
  }
  cJSON* wires = cJSON_AddArrayToObject(o, "wires");
  for (const BoardWire& w : b.wires) {
    cJSON* e = cJSON_CreateObject();
    cJSON_AddItemToObject(e, "a", arr2(w.a));
    cJSON_AddItemToObject(e, "b", arr2(w.b));
    cJSON_AddNumberToObject(e, "width_mm", w.width_mm);
    cJSON_AddItemToArray(wires, e);
  }
  cJSON* dots = cJSON_AddArrayToObject(o, "dots");
  for (const BoardDot& d : b.dots) {
    cJSON* e = cJSON_CreateObject();
    cJSON_AddItemToObject(e, "centre", arr2(d.centre));
    cJSON_AddNumberToObject(e, "diameter_mm", d.diameter_mm);
    cJSON_AddItemToArray(dots, e);
  }
  cJSON* pts = cJSON_AddArrayToObject(o, "points");
  for (const auto& [id, X] : b.points) {
    cJSON* e = cJSON_CreateObject();
    cJSON_AddNumberToObject(e, "id", id);
    cJSON_AddNumberToObject(e, "x", X.x());
    cJSON_AddNumberToObject(e, "y", X.y());
    cJSON_AddNumberToObject(e, "z", X.z());
    cJSON_AddItemToArray(pts, e);
  }
  char* text = cJSON_Print(o);
  std::string s(text ? text : "");
  cJSON_free(text);
  return s + "\n";
}

Board board_from_json(const std::string& text, const std::string& src) {
  Json root(parse_phantom(text, src, "carm-board"), cJSON_Delete);
  const cJSON* o = root.get();
  Board b;
  const cJSON* name = cJSON_GetObjectItemCaseSensitive(o, "name");
  if (name && !cJSON_IsString(name)) fail(src, "name: must be a string");
  b.name = name ? name->valuestring : "";
  b.width_mm = num(o, "width_mm", src, "");
  b.height_mm = num(o, "height_mm", src, "");
  const cJSON* g = object(o, "grid", src, "");
  b.grid.rows = whole(g, "rows", src, "grid.");
  b.grid.cols = whole(g, "cols", src, "grid.");
  b.grid.pitch_mm = num(g, "pitch_mm", src, "grid.");
  b.grid.origin_mm = vec2(g, "origin_mm", src, "grid.");
  b.grid.first_id = whole(g, "first_id", src, "grid.");
  if (cJSON_GetObjectItemCaseSensitive(o, "material")) {
    const cJSON* m = object(o, "material", src, "");
    b.material.wire_mu_per_mm = num(m, "wire_mu_per_mm", src, "material.");
    b.material.dot_mu_per_mm = num(m, "dot_mu_per_mm", src, "material.");
    b.material.dot_thickness_mm = num(m, "dot_thickness_mm", src, "material.");
    b.material.substrate_mu_per_mm = num(m, "substrate_mu_per_mm", src, "material.");
    b.material.substrate_thickness_mm = num(m, "substrate_thickness_mm", src, "material.");
  }
  const cJSON* code = object(o, "code", src, "");
  b.code.rows = whole(code, "rows", src, "code.");
  b.code.cols = whole(code, "cols", src, "code.");
  b.code_dot_diameter_mm = num(code, "dot_diameter_mm", src, "code.");
  if (cJSON_GetObjectItemCaseSensitive(code, "seed")) b.code_seed = whole(code, "seed", src, "code.");
  // The grid first: the code's size and every loop below are bounded by it.
  if (b.grid.rows < 2 || b.grid.rows > 1000 || b.grid.cols < 2 || b.grid.cols > 1000 ||
      b.code.rows != b.grid.rows - 1 || b.code.cols != b.grid.cols - 1)
    validate_board(b, src);  // names the field
  const cJSON* cells = array(code, "cells", src, "code.");
  if (cJSON_GetArraySize(cells) != b.code.rows)
    fail(src, "code.cells: must be an array of code.rows (" + std::to_string(b.code.rows) +
                  ") strings, not " + std::to_string(cJSON_GetArraySize(cells)));
  b.code.bits.assign(size_t(b.code.rows) * size_t(b.code.cols), 0);
  for (int r = 0; r < b.code.rows; ++r) {
    const cJSON* s = cJSON_GetArrayItem(cells, r);
    const std::string at = "code.cells[" + std::to_string(r) + "]";
    if (!cJSON_IsString(s) || int(std::string(s->valuestring).size()) != b.code.cols)
      fail(src, at + ": must be a string of code.cols '0'/'1'");
    for (int c = 0; c < b.code.cols; ++c) {
      const char ch = s->valuestring[c];
      if (ch != '0' && ch != '1') fail(src, at + ": holds a character other than 0/1");
      b.code.bits[size_t(r) * b.code.cols + c] = ch == '1';
    }
  }
  const cJSON* e = nullptr;
  int i = 0;
  cJSON_ArrayForEach(e, array(o, "wires", src, "")) {
    const std::string at = "wires[" + std::to_string(i++) + "].";
    if (!cJSON_IsObject(e)) fail(src, at.substr(0, at.size() - 1) + ": must be an object");
    b.wires.push_back({vec2(e, "a", src, at), vec2(e, "b", src, at), num(e, "width_mm", src, at)});
  }
  i = 0;
  cJSON_ArrayForEach(e, array(o, "dots", src, "")) {
    const std::string at = "dots[" + std::to_string(i++) + "].";
    if (!cJSON_IsObject(e)) fail(src, at.substr(0, at.size() - 1) + ": must be an object");
    b.dots.push_back({vec2(e, "centre", src, at), num(e, "diameter_mm", src, at)});
  }
  i = 0;
  cJSON_ArrayForEach(e, array(o, "points", src, "")) {
    const std::string at = "points[" + std::to_string(i++) + "].";
    if (!cJSON_IsObject(e)) fail(src, at.substr(0, at.size() - 1) + ": must be an object");
    const int id = whole(e, "id", src, at);
    if (b.points.count(id)) fail(src, at + "id: " + std::to_string(id) + " appears twice");
    b.points[id] =
        Eigen::Vector3d(num(e, "x", src, at), num(e, "y", src, at), num(e, "z", src, at));
  }
  validate_board(b, src);
  return b;
}

Board read_board(const std::string& path) {
  return board_from_json(read_phantom_text(path), path);
}

void write_board(const Board& b, const std::string& path) {
  validate_board(b, path);
  try {
    write_file_atomic(path, board_to_json(b));  // util/file_io.hpp, through one OutputSet
  } catch (const std::runtime_error& e) {
    throw BoardError(e.what());
  }
}

std::string board_svg(const Board& b) {
  std::ostringstream s;
  const double m = 10.0;  // margin for the labels, mm
  const double w = b.width_mm + 2 * m, h = b.height_mm + 2 * m;
  s.precision(10);
  s << "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
    << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << w << "mm\" height=\"" << h
    << "mm\" viewBox=\"" << -b.width_mm / 2 - m << ' ' << -b.height_mm / 2 - m << ' ' << w << ' '
    << h << "\">\n"
    << "<!-- " << b.name << ": 1 unit = 1 mm, board frame X right, Y down (rows), Z into the page."
    << " Control point id = " << b.grid.first_id << " + " << b.grid.cols << " row + col. -->\n"
    << "<rect x=\"" << -b.width_mm / 2 << "\" y=\"" << -b.height_mm / 2 << "\" width=\""
    << b.width_mm << "\" height=\"" << b.height_mm
    << "\" fill=\"none\" stroke=\"black\" stroke-width=\"0.2\"/>\n";
  for (const BoardWire& wi : b.wires)
    s << "<line x1=\"" << wi.a.x() << "\" y1=\"" << wi.a.y() << "\" x2=\"" << wi.b.x() << "\" y2=\""
      << wi.b.y() << "\" stroke=\"black\" stroke-width=\"" << wi.width_mm << "\"/>\n";
  for (const BoardDot& d : b.dots)
    s << "<circle cx=\"" << d.centre.x() << "\" cy=\"" << d.centre.y() << "\" r=\""
      << d.diameter_mm / 2 << "\" fill=\"black\"/>\n";
  const int R = b.grid.rows - 1, C = b.grid.cols - 1;
  const int corner[4][2] = {{0, 0}, {0, C}, {R, 0}, {R, C}};
  for (const auto& rc : corner) {
    const Eigen::Vector2d x = b.crossing(rc[0], rc[1]);
    const double dy = rc[0] == 0 ? -4.0 : 7.0;
    s << "<text x=\"" << x.x() << "\" y=\"" << x.y() + dy
      << "\" font-size=\"4\" text-anchor=\"middle\">id " << b.id(rc[0], rc[1]) << "</text>\n";
  }
  s << "</svg>\n";
  return s.str();
}

}  // namespace carm::fit
