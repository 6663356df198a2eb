// carm-xray-sim: renders X-ray images of a phantom (a wire board, or a bead phantom: a plate
// of spheres or a 3-D bead phantom) over a simulated C-arm's views and writes them with the
// dataset of their true control points (noise-free projections) and the truth.

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <opencv2/imgcodecs.hpp>
#include <string>
#include <vector>

#include "board/beads.hpp"
#include "board/board.hpp"
#include "cli_options/cli_options.hpp"
#include "dataset/dataset.hpp"
#include "dataset/physical_ranges.hpp"
#include "imageio/imageio.hpp"
#include "sim/sim.hpp"
#include "util/option_range.hpp"
#include "util/output_set.hpp"
#include "xray_sim/beads_render.hpp"
#include "xray_sim/xray_sim.hpp"

using namespace carm::fit;

namespace {

// Detector pitches of real C-arms (flat panels 0.15..0.2 mm, intensifiers with a camera up
// to about 0.4 mm), and wire diameters a board can carry.
constexpr double kMinPixelMm = 0.15, kMaxPixelMm = 0.4;
constexpr double kMinWireMm = 0.1, kMaxWireMm = 5.0;

const char* kUsage =
    "usage: carm-xray-sim -o OUTDIR [options]\n"
    "Writes OUTDIR/view_NNN.png (16-bit; view_NNN.dcm with --dicom), OUTDIR/dataset.json\n"
    "(the true crossings, no noise, each view naming its image) and OUTDIR/truth.json\n"
    "(tools/sim's truth file), all together or not at all (docs/usage.md, Outputs).\n"
    "Exit status: 0 written, 1 bad board file or a failed write, 2 usage or a refused\n"
    "output path.\n"
    "  -o, --out DIR       output folder (created if absent)\n"
    "  --board FILE        phantom JSON: a wire board (carm-board) or a bead phantom\n"
    "                      (carm-beads: spheres as exact chords, docs/board.md); default:\n"
    "                      the default board of docs/board.md\n"
    "  --seed N            noise seed; with --random also the C-arm's (default 1)\n"
    "  --random            a random non-ideal C-arm (default: tools/sim's fixed one)\n"
    "  --sid MM            SID (default 1000)\n"
    "  --views A:B,A:B     orientations in degrees (default: the paper's 56-view grid)\n"
    "  --photons N         quanta per unattenuated pixel, Poisson counts, 0 = no noise\n"
    "                      (default 20000; 0 or 1..1e12)\n"
    "  --supersample S     samples per pixel per axis (default 3)\n"
    "  --blur PX           detector blur sigma 0..100 px (default 0.5)\n"
    "  --focal-blur PX     focal-spot blur sigma 0..100 px (default 0.4); the image is\n"
    "                      blurred by hypot(focal, detector), before the noise\n"
    "  --bits B            output bits 8..16 (default 14; 12 = 0..4095 in a 16-bit PNG)\n"
    "  --invert            PNG values stored as 2^bits - 1 - v: wires bright, as a display\n"
    "                      image (the exact complement of the image without it)\n"
    "  --pixel-mm P        detector pixel pitch 0.15..0.4 mm (default 0.4); the image size\n"
    "                      is kept (the field of view scales with P), f = (sid + delta) / P\n"
    "                      in the truth, so the dataset's points stay exact\n"
    "  --size N            image width and height 256..4096 px (default 1024); the principal\n"
    "                      point keeps its offset from the image centre (to keep the field\n"
    "                      of view of 1024 px at 0.4 mm, give --size 409.6 / P)\n"
    "  --wire-mm D         every wire's diameter (round) or width and height (flat), mm,\n"
    "                      0.1..5 and below the grid pitch (default: the board file's)\n"
    "  --wire-profile round|flat\n"
    "                      wire cross-section: round rod (default) or flat bar of square\n"
    "                      cross-section (flat top), the exact chord through either\n"
    "                      Projected wire width in px = D * SID / (source-to-board) / P;\n"
    "                      the default C-arm's board is 725 mm from the source, so 1 mm\n"
    "                      wires are 3.45 px at SID 1000 and 0.4 mm (magnification 1.38)\n"
    "  --intensifier       image-intensifier field: dark outside 0.48 min(W, H), pincushion\n"
    "                      and S-distortion varying with the orientation (xray_sim.hpp);\n"
    "                      dataset.json keeps the true undistorted projections, truth.json\n"
    "                      gets the per-view distortion under \"intensifier\"\n"
    "  --collimate F       collimator: open centred rectangle of fraction F (0.05..1) of\n"
    "                      width and height, 5 % transmission outside, 2 px penumbra\n"
    "                      (dataset.json still lists the points behind the shutters)\n"
    "  --clutter A         background clutter of amplitude A (mu * length, e.g. 0.5): smooth\n"
    "                      blobs, a table gradient and 2-3 straight bars, seeded per view\n"
    "  --no-clutter-bars   with --clutter: the smooth part only (blobs and table slab), a\n"
    "                      soft anatomical background without catheter-like bars\n"
    "  --dicom             write each view as view_NNN.dcm instead of a PNG: XA image\n"
    "                      storage, 16 bits allocated, --bits stored, with the view's\n"
    "                      (0018,1510) alpha, (0018,1511) beta, (0018,1110) SID, (0018,1164)\n"
    "                      detector pixel pitch, Manufacturer \"carm\", Model \"carm-xray-sim\";\n"
    "                      the folder then fits as it is: carm-fit OUTDIR --phantom BOARD.json\n"
    "  --monochrome1       with --dicom: MONOCHROME1, the values stored inverted\n"
    "                      (2^bits - 1 - v) as some consoles store them; displays the same\n";

const carm::cli::Program kCli{"carm-xray-sim", kUsage};

std::vector<Orientation> parse_views(const std::string& s) {
  std::vector<Orientation> out;
  size_t at = 0;
  while (at <= s.size()) {
    const size_t comma = std::min(s.find(',', at), s.size());
    const std::string item = s.substr(at, comma - at);
    const size_t colon = item.find(':');
    if (colon == std::string::npos)
      kCli.usage_error("--views: item \"" + item + "\" is not ALPHA:BETA");
    out.push_back({kCli.number("--views", item.substr(0, colon)),
                   kCli.number("--views", item.substr(colon + 1))});
    at = comma + 1;
  }
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  std::string out, board_path;
  std::uint64_t seed = 1;
  bool random = false, intensifier = false, dicom = false, monochrome1 = false;
  bool collimate_given = false, no_clutter_bars = false;
  double pixel_mm = -1, wire_mm = -1;  // < 0: the C-arm's pitch, the board file's wires
  long long size_px = 0;             // 0: the C-arm's image size
  double sid = 1000;
  std::vector<Orientation> views = paper_grid();
  XrayOptions xo;
  xo.width = 0;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto val = [&]() -> std::string { return kCli.value(argc, argv, &i); };
    if (a == "-o" || a == "--out")
      out = val();
    else if (a == "--board")
      board_path = val();
    else if (a == "--seed")
      seed = std::uint64_t(kCli.integer(a, val(), 0, 1LL << 53));  // exact in a double
    else if (a == "--random")
      random = true;
    else if (a == "--sid")
      sid = kCli.number(a, val());
    else if (a == "--views")
      views = parse_views(val());
    else if (a == "--photons")
      xo.photons = kCli.number(a, val());
    else if (a == "--supersample")
      xo.supersample = int(kCli.integer(a, val(), 1, 16));
    else if (a == "--blur")
      xo.detector_blur_px = kCli.number(a, val());
    else if (a == "--focal-blur")
      xo.focal_blur_px = kCli.number(a, val());
    else if (a == "--invert")
      xo.invert = true;
    else if (a == "--pixel-mm")
      pixel_mm = kCli.number(a, val());
    else if (a == "--size")
      size_px = kCli.integer(a, val(), 256, 4096);
    else if (a == "--wire-mm")
      wire_mm = kCli.number(a, val());
    else if (a == "--wire-profile") {
      const std::string p = val();
      if (p == "round")
        xo.wire_profile = WireProfile::Round;
      else if (p == "flat")
        xo.wire_profile = WireProfile::Flat;
      else
        kCli.usage_error("--wire-profile: expected round or flat, got \"" + p + "\"");
    } else if (a == "--no-clutter-bars")
      no_clutter_bars = true;
    else if (a == "--intensifier")
      intensifier = true;
    else if (a == "--collimate")
      xo.collimate = kCli.number(a, val()), collimate_given = true;
    else if (a == "--clutter")
      xo.clutter = kCli.number(a, val());
    else if (a == "--bits")
      xo.bits = int(kCli.integer(a, val(), 1, 16));
    else if (a == "--dicom")
      dicom = true;
    else if (a == "--monochrome1")
      monochrome1 = true;
    else if (a == "-h" || a == "--help") {
      std::fputs(kUsage, stdout);
      return 0;
    } else
      kCli.usage_error("unknown argument \"" + a + "\"");
  }
  if (out.empty()) kCli.usage_error("-o OUTDIR is required");
  if (monochrome1 && !dicom) kCli.usage_error("--monochrome1 needs --dicom");
  if (xo.invert && dicom)
    kCli.usage_error("--invert is for PNG output; with --dicom use --monochrome1");
  if (no_clutter_bars && xo.clutter <= 0) kCli.usage_error("--no-clutter-bars needs --clutter A");
  xo.clutter_bars = !no_clutter_bars;
  // Each option by name, before any work (the renderer's own checks do not name them).
  std::vector<std::string> bad = {
      range_error("--sid", sid, kSidMinMm, kSidMaxMm, "mm"),
      range_error("--photons", xo.photons, 0, 1e12),
      range_error("--blur", xo.detector_blur_px, 0, 100, "px"),
      range_error("--focal-blur", xo.focal_blur_px, 0, 100, "px"),
      pixel_mm != -1 ? range_error("--pixel-mm", pixel_mm, kMinPixelMm, kMaxPixelMm, "mm") : "",
      wire_mm != -1 ? range_error("--wire-mm", wire_mm, kMinWireMm, kMaxWireMm, "mm") : "",
      range_error("--bits", xo.bits, 8, 16),
      collimate_given ? range_error("--collimate", xo.collimate, 0.05, 1) : "",
      range_error("--clutter", xo.clutter, 0, 20)};
  for (const Orientation& o : views) {
    bad.push_back(range_error("--views", o.alpha_deg, -kAlphaMaxAbsDeg, kAlphaMaxAbsDeg, "deg"));
    bad.push_back(range_error("--views", o.beta_deg, -kBetaMaxAbsDeg, kBetaMaxAbsDeg, "deg"));
  }
  for (const std::string& b : bad)
    if (!b.empty()) kCli.usage_error(b);
  OutputSet output("carm-xray-sim");
  const std::string ds_path = out + "/dataset.json", truth_path = out + "/truth.json";
  // The set's files: dataset, truth, then one image per view.
  auto declare = [&](OutputSet* set, size_t n_views, std::vector<std::string>* names) {
    set->input(board_path, "the board file (--board)");
    set->folder(out);  // parents too, like mkdir -p
    set->output(ds_path, "the dataset", "-o");
    set->output(truth_path, "the truth file", "-o");
    for (size_t i = 0; i < n_views; ++i) {
      char name[32];
      std::snprintf(name, sizeof name, dicom ? "view_%03zu.dcm" : "view_%03zu.png", i);
      names->push_back(name);
      set->output(out + "/" + name, "the image", "-o");
    }
  };
  try {
    {
      // Before the board is read: every image name any view could get (the views without
      // enough crossings in the frame are dropped later, so this is an upper bound).
      OutputSet all("carm-xray-sim");
      std::vector<std::string> unused;
      declare(&all, views.size(), &unused);
      all.check();
    }
    Phantom phantom = board_path.empty() ? Phantom(default_board()) : read_phantom(board_path);
    Board* board = std::get_if<Board>(&phantom);
    const BeadPhantom* beads = std::get_if<BeadPhantom>(&phantom);
    if (beads && (wire_mm > 0 || xo.wire_profile != WireProfile::Round))
      kCli.usage_error(std::string(wire_mm > 0 ? "--wire-mm" : "--wire-profile") + ": " +
                       board_path + " is a bead phantom, which has no wires");
    if (wire_mm > 0) {
      if (wire_mm >= board->grid.pitch_mm)
        kCli.usage_error(range_error("--wire-mm", wire_mm, kMinWireMm, board->grid.pitch_mm, "mm") +
                         " (the board's grid pitch; the wires would merge)");
      for (BoardWire& w : board->wires) w.width_mm = wire_mm;
    }
    SimCarm carm = random ? random_carm(seed) : default_carm();
    if (pixel_mm > 0) carm.pixel_pitch_mm = pixel_mm;
    if (size_px > 0) {
      // Same principal-point offset from the image centre, in px.
      carm.sag.cu += 0.5 * double(size_px - carm.width);
      carm.sag.cv += 0.5 * double(size_px - carm.height);
      carm.width = carm.height = int(size_px);
    }
    SimOptions so;
    so.seed = seed;
    so.sids = {sid};
    so.orientations = views;
    so.noise_px = 0.0;
    so.phantom = board ? board->points : bead_points(*beads);
    so.phantom_name = board ? board->name : beads->name;
    so.min_view_points = 6;
    SimTruth truth;
    Dataset d = simulate(carm, so, &truth);  // projections only: cheap
    // Checked again and locked before the rendering.
    std::vector<std::string> names;
    declare(&output, d.views.size(), &names);
    output.lock();
    xo.width = carm.width;
    xo.height = carm.height;
    std::string distortions;  // truth.json's "intensifier" array
    for (size_t i = 0; i < d.views.size(); ++i) {
      const char* name = names[i].c_str();
      const std::string image_path = out + "/" + names[i];
      xo.seed = seed * 1000003u + i;
      if (intensifier) {
        xo.intensifier =
            intensifier_for_view(d.views[i].alpha_deg, d.views[i].beta_deg, xo.width, xo.height);
        const Intensifier& q = xo.intensifier;
        char buf[400];
        std::snprintf(buf, sizeof buf,
                      "%s\n\t\t{\"view\": %zu, \"image\": \"%s\", \"cx\": %.17g, \"cy\": %.17g, "
                      "\"k1\": %.17g, \"k2\": %.17g, \"s_rad\": %.17g, \"scale_px\": %.17g, "
                      "\"field_radius_px\": %.17g}",
                      i ? "," : "", i, name, q.cx, q.cy, q.k1, q.k2, q.s, q.scale, q.field_radius);
        distortions += buf;
      }
      const auto t0 = std::chrono::steady_clock::now();
      const cv::Mat img = board ? render_xray(*board, truth.views[i].P, xo)
                                : render_beads(*beads, truth.views[i].P, xo);
      if (dicom) {
        ImageMeta meta;
        meta.bits_stored = xo.bits;
        meta.has_alpha = meta.has_beta = meta.has_sid = meta.has_spacing = true;
        meta.alpha_deg = d.views[i].alpha_deg;
        meta.beta_deg = d.views[i].beta_deg;
        meta.sid_mm = d.views[i].sid_mm;
        meta.pixel_spacing_mm = carm.pixel_pitch_mm;
        meta.manufacturer = "carm";
        meta.model = "carm-xray-sim";
        meta.photometric = monochrome1 ? "MONOCHROME1" : "MONOCHROME2";
        cv::Mat img16;
        img.convertTo(img16, CV_16U);  // --bits 8 renders CV_8U; the values stay
        output.write_with(image_path,
                          [&](const std::string& temp) { save_dicom(temp, {img16}, meta); });
      } else {
        std::vector<unsigned char> png;
        if (!cv::imencode(".png", img, png)) throw ImageError(image_path + ": PNG encoding failed");
        output.write(image_path, png);
      }
      const double ms =
          std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
      std::printf("view %zu/%zu alpha %.1f beta %.1f: %s (%zu %s, %.0f ms)\n", i + 1,
                  d.views.size(), d.views[i].alpha_deg, d.views[i].beta_deg, name,
                  d.views[i].points.size(), board ? "crossings" : "beads", ms);
      std::fflush(stdout);
      d.views[i].image = name;
    }
    std::string tj = truth_to_json(truth);
    // Top-level keys appended after the simulator's own.
    auto append_keys = [&tj](const std::string& keys) {
      const size_t close = tj.rfind('}');
      if (close == std::string::npos) throw std::runtime_error("truth.json: malformed text");
      tj = tj.substr(0, close) + ",\n" + keys + "\n}\n";
    };
    {
      // The conditions the images were rendered under, for benchmarks and reports.
      char phantom_keys[300];
      if (board)
        std::snprintf(phantom_keys, sizeof phantom_keys,
                      "\"wire_profile\": \"%s\", \"wire_diameter_mm\": %.17g, \"wire_mu_per_mm\": %.17g",
                      xo.wire_profile == WireProfile::Flat ? "flat" : "round",
                      board->wires.empty() ? 0.0 : board->wires.front().width_mm,
                      board->material.wire_mu_per_mm);
      else
        std::snprintf(phantom_keys, sizeof phantom_keys,
                      "\"phantom\": \"beads\", \"bead_mu_per_mm\": %.17g, \"substrate_mu_per_mm\": "
                      "%.17g, \"substrate_thickness_mm\": %.17g",
                      beads->material.bead_mu_per_mm, beads->material.substrate_mu_per_mm,
                      beads->material.substrate_thickness_mm);
      char buf[900];
      std::snprintf(
          buf, sizeof buf,
          "\t\"rendering\": {%s, \"photons\": %.17g, \"focal_blur_px\": %.17g, "
          "\"detector_blur_px\": %.17g, \"blur_sigma_px\": %.17g, \"bits\": %d, "
          "\"full_scale\": %.17g, \"invert\": %s, \"clutter\": %.17g, \"clutter_bars\": %s, "
          "\"supersample\": %d}",
          phantom_keys, xo.photons, xo.focal_blur_px, xo.detector_blur_px,
          std::hypot(xo.focal_blur_px, xo.detector_blur_px), xo.bits, xo.full_scale,
          xo.invert ? "true" : "false", xo.clutter, xo.clutter_bars ? "true" : "false",
          xo.supersample);
      append_keys(buf);
    }
    if (intensifier) {
      // D(p) = c + (1 + k1 rho^2 + k2 rho^4) Rot(s rho^2) (p - c), rho = |p - c| /
      // scale_px, maps the true projection p to the image.
      append_keys(
          "\t\"intensifier_model\": \"D(p) = c + (1 + k1 rho^2 + k2 rho^4) Rot(s rho^2) "
          "(p - c), rho = |p - c| / scale_px; p = true projection, D(p) = image position\",\n"
          "\t\"intensifier\": [" +
          distortions + "]");
    }
    output.write(ds_path, dataset_to_json(d, ds_path));
    output.write(truth_path, tj);
    output.commit();
    std::printf("wrote %s/dataset.json, truth.json and %zu images\n", out.c_str(), names.size());
  } catch (const OutputPathError& e) {
    std::fprintf(stderr, "carm-xray-sim: %s\n%s\n", e.what(), output.written_line().c_str());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "carm-xray-sim: %s\n%s\n", e.what(), output.written_line().c_str());
    return 1;
  }
  return 0;
}
