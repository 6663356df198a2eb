// carm-board: writes the default board (the paper's phantom with this project's dot code)
// as JSON, and the SVG drawing for manufacture of a board file.
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <string>

#include "board/board.hpp"

using namespace carm::fit;

namespace {

void usage() {
  std::puts(
      "usage: carm-board [--in BOARD.json] [--json OUT.json] [--svg OUT.svg]\n"
      "  Without --in, uses the default board (docs/board.md: 266 mm, 27 x 27 wire\n"
      "  crossings at 10 mm, 1 mm wires, a 3 mm centre dot, 1 mm code dots).\n"
      "  --json writes the board file, --svg its drawing (1 unit = 1 mm).");
}

}  // namespace

int main(int argc, char** argv) {
  std::string in, json, svg;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&](std::string* out) {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "carm-board: %s needs a file name\n", a.c_str());
        std::exit(2);
      }
      *out = argv[++i];
    };
    if (a == "--in")
      value(&in);
    else if (a == "--json")
      value(&json);
    else if (a == "--svg")
      value(&svg);
    else if (a == "-h" || a == "--help") {
      usage();
      return 0;
    } else {
      std::fprintf(stderr, "carm-board: unknown argument '%s' (see --help)\n", a.c_str());
      return 2;
    }
  }
  if (json.empty() && svg.empty()) {
    usage();
    return 2;
  }
  try {
    const Board b = in.empty() ? default_board() : read_board(in);
    if (!json.empty()) {
      write_board(b, json);
      std::printf("wrote %s (%zu control points, %zu dots)\n", json.c_str(), b.points.size(),
                  b.dots.size());
    }
    if (!svg.empty()) {
      const std::string tmp = svg + ".tmp";
      std::ofstream out(tmp, std::ios::trunc);
      out << board_svg(b);
      out.close();
      if (!out.good() || std::rename(tmp.c_str(), svg.c_str()) != 0) {
        std::remove(tmp.c_str());
        std::fprintf(stderr, "carm-board: cannot write %s\n", svg.c_str());
        return 1;
      }
      std::printf("wrote %s\n", svg.c_str());
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "carm-board: %s\n", e.what());
    return 1;
  }
  return 0;
}
