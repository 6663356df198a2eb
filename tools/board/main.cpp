// carm-board: writes the default board (the paper's phantom with this project's dot code)
// as JSON, and the SVG drawing for manufacture of a board file; or a built-in bead plate.
#include <cstdio>
#include <cstdlib>
#include <string>

#include "board/bead_volume.hpp"
#include "board/beads.hpp"
#include "board/board.hpp"
#include "util/output_set.hpp"

using namespace carm::fit;

namespace {

void usage() {
  std::puts(
      "usage: carm-board [--in BOARD.json] [--json OUT.json] [--svg OUT.svg]\n"
      "       carm-board --plate symmetric|marker --json OUT.json\n"
      "       carm-board --volume --json OUT.json\n"
      "  Without --in, uses the default board (docs/board.md: 266 mm, 27 x 27 wire\n"
      "  crossings at 10 mm, 1 mm wires, a 3 mm centre dot, 1 mm code dots).\n"
      "  --json writes the board file, --svg its drawing (1 unit = 1 mm); both appear\n"
      "  together or not at all, and neither may replace --in (docs/usage.md, Outputs).\n"
      "  --plate writes a built-in bead plate instead (docs/board.md, Bead phantoms: 25\n"
      "  steel spheres of 3 mm, 5 x 5 at 20 mm on acrylic; symmetric, labelled from a hint,\n"
      "  or with a 5 mm marker sphere); it has no drawing. --volume writes the default 3-D\n"
      "  bead phantom (18 steel beads, anchors of 6 and 4 mm, in an acrylic block).\n"
      "Exit status: 0 written, 1 bad board file or a failed write, 2 usage or a refused\n"
      "output path.");
}

}  // namespace

int main(int argc, char** argv) {
  std::string in, json, svg, plate;
  bool volume = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&](std::string* out) {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "carm-board: %s needs a file name\nNothing was written.\n", a.c_str());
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
    else if (a == "--plate")
      value(&plate);
    else if (a == "--volume")
      volume = true;
    else if (a == "-h" || a == "--help") {
      usage();
      return 0;
    } else {
      std::fprintf(stderr, "carm-board: unknown argument '%s' (see --help)\nNothing was written.\n",
                   a.c_str());
      return 2;
    }
  }
  if (json.empty() && svg.empty()) {
    usage();
    std::fprintf(stderr, "carm-board: give --json, --svg or both\nNothing was written.\n");
    return 2;
  }
  if (!plate.empty() && plate != "symmetric" && plate != "marker") {
    std::fprintf(stderr, "carm-board: --plate: expected symmetric or marker, got \"%s\"\nNothing was written.\n", plate.c_str());
    return 2;
  }
  if (volume && !plate.empty()) {
    std::fprintf(stderr, "carm-board: --volume and --plate: give one\nNothing was written.\n");
    return 2;
  }
  if (volume) plate = "volume";
  if (!plate.empty() && (!in.empty() || !svg.empty() || json.empty())) {
    std::fprintf(stderr, "carm-board: --plate goes with --json only (a bead plate has no --in and no drawing)\nNothing was written.\n");
    return 2;
  }
  OutputSet out("carm-board");
  try {
    if (!plate.empty()) {
      const BeadPhantom p = volume ? default_volume_phantom() : builtin_sphere_plate(plate == "marker");
      out.output(json, "the new bead phantom file", "--json");
      out.lock();
      validate_beads(p, json);
      out.write(json, beads_to_json(p));
      out.commit();
      std::printf("%s: %s, %zu beads\n%s\n", json.c_str(), p.name.c_str(), p.beads.size(),
                  out.written_line().c_str());
      return 0;
    }
    out.input(in, "the board file (--in)");
    if (!json.empty()) out.output(json, "the new board file", "--json");
    if (!svg.empty()) out.output(svg, "the drawing", "--svg");
    out.lock();
    const Board b = in.empty() ? default_board() : read_board(in);
    if (!json.empty()) {
      validate_board(b, json);
      out.write(json, board_to_json(b));
    }
    if (!svg.empty()) out.write(svg, board_svg(b));
    out.commit();
    if (!json.empty())
      std::printf("%s: %zu control points, %zu dots\n", json.c_str(), b.points.size(),
                  b.dots.size());
    std::printf("%s\n", out.written_line().c_str());
  } catch (const OutputPathError& e) {
    std::fprintf(stderr, "carm-board: %s\n%s\n", e.what(), out.written_line().c_str());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "carm-board: %s\n%s\n", e.what(), out.written_line().c_str());
    return 1;
  }
  return 0;
}
