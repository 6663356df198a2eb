// carm-export: a calibrated model's projection matrices along a trajectory, in the formats
// reconstruction toolkits read (docs/export.md). Every matrix is the C runtime's answer
// (carm_load / carm_eval), so it is exactly what the console gets from carm-query.
#include "carm/carm.h"
#include "carm_export/export_formats.hpp"
#include "carm_export/rtk_geometry.hpp"
#include "carm_export/trajectory.hpp"
#include "cli_options/cli_options.hpp"
#include "util/file_io.hpp"
#include "util/option_range.hpp"
#include "util/output_set.hpp"

#include <cstdio>
#include <ctime>
#include <iostream>
#include <string>
#include <vector>

using namespace carm::exporter;

namespace {

const char* kUsage = R"(usage: carm-export MODEL.carm --format rtk|projtable|csv|json
                   (--trajectory FILE | --grid alpha=A,beta=B,sid=S) -o OUT [--extrapolate]
                   [--square-pixels PX]

Evaluates MODEL.carm with the C runtime at every console read-out of the trajectory and
writes the projection matrices to OUT (docs/export.md):
  rtk        RTK's ThreeDCircularProjectionGeometry XML (exact for square pixels, no skew)
  projtable  CONRAD's projection table, version 3 (mirrored in u, as carm-import-projtable reads)
  csv        alpha_deg,beta_deg,sid_mm,P00..P23,flags, one line per read-out
  json       the same as a JSON document, one view per line
options:
  --trajectory FILE  lines "alpha beta sid" (deg, deg, mm); '#' starts a comment
  --grid SPEC        alpha=START:STOP:STEP or a value, likewise beta= and sid=, e.g.
                     alpha=-60:60:5,beta=-30:30:10,sid=1000 (sid outer, alpha fastest)
  -o OUT             the output file (written atomically; never one of the inputs)
  --extrapolate      export read-outs outside the model's calibrated domain too (flagged)
  --square-pixels PX rtk only: export a view with skew or non-square pixels (a flex model)
                     as the nearest square-pixel camera when that moves its image points
                     by at most PX; above, the view is refused
  --quiet            only errors
exit status: 0 ok, 1 bad trajectory or a read-out the model cannot answer (the message names
it) or a failed write, 2 bad usage or a refused output path, 3 the model cannot be read
)";

const carm::cli::Program kProgram{"carm-export", kUsage};

const char* kind_name(carm_model_kind k) {
  switch (k) {
    case CARM_KIND_M1: return "m1";
    case CARM_KIND_M2: return "m2";
    case CARM_KIND_M3: return "m3";
    case CARM_KIND_DUMAY: return "dumay";
    case CARM_KIND_PER_VIEW: return "per-view";
    case CARM_KIND_FLEX: return "flex";
    default: return "unknown";
  }
}

// The model's calibrated domain, named per quantity; "" when r lies inside.
std::string domain_error(const Readout& r, const carm_info& info) {
  using carm::fit::range_error;
  for (const std::string& e :
       {range_error(r.where + ": alpha", r.alpha_deg, info.alpha_min_deg, info.alpha_max_deg, "deg"),
        range_error(r.where + ": beta", r.beta_deg, info.beta_min_deg, info.beta_max_deg, "deg"),
        range_error(r.where + ": sid", r.sid_mm, info.sid_min_mm, info.sid_max_mm, "mm")})
    if (!e.empty()) return e;
  return "";
}

// CONRAD's second line is a date: the model's creation time (UTC) when it records one, so
// that one model and one trajectory always give the same bytes.
std::string table_date(const carm_info& info) {
  if (!info.has_meta) return "date unknown (model without META)";
  const std::time_t t = static_cast<std::time_t>(info.created_unix_s);
  std::tm tm{};
  char buf[64];
  if (!gmtime_r(&t, &tm) || !std::strftime(buf, sizeof buf, "%a %b %d %H:%M:%S UTC %Y", &tm))
    return "date unknown";
  return buf;
}

[[noreturn]] void fail(int code, const std::string& message, const carm::fit::OutputSet* out) {
  std::cerr << "carm-export: " << message << "\n"
            << (out ? out->written_line() : std::string("Nothing was written.")) << "\n";
  std::exit(code);
}

}  // namespace

int main(int argc, char** argv) {
  std::string model_path, format, trajectory_path, grid, out_path;
  bool extrapolate = false, quiet = false;
  double square_pixels_px = 0;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "-h" || a == "--help") {
      std::cout << kUsage;
      return 0;
    } else if (a == "--format") format = kProgram.value(argc, argv, &i);
    else if (a == "--trajectory") trajectory_path = kProgram.value(argc, argv, &i);
    else if (a == "--grid") grid = kProgram.value(argc, argv, &i);
    else if (a == "-o" || a == "--out") out_path = kProgram.value(argc, argv, &i);
    else if (a == "--extrapolate") extrapolate = true;
    else if (a == "--square-pixels")
      square_pixels_px = kProgram.number(a, kProgram.value(argc, argv, &i));
    else if (a == "--quiet") quiet = true;
    else if (!a.empty() && a[0] == '-') kProgram.usage_error("unknown option " + a);
    else if (model_path.empty()) model_path = a;
    else kProgram.usage_error("one model file only (got " + model_path + " and " + a + ")");
  }
  if (model_path.empty()) kProgram.usage_error("no model file given");
  if (format != "rtk" && format != "projtable" && format != "csv" && format != "json")
    kProgram.usage_error(format.empty() ? "--format is required (rtk, projtable, csv or json)"
                                        : "--format must be rtk, projtable, csv or json, not \"" +
                                              format + "\"");
  if (square_pixels_px != 0 && format != "rtk")
    kProgram.usage_error(
        "--square-pixels applies to --format rtk only (the other formats "
        "keep the full 3x4 matrix)");
  if (square_pixels_px < 0)
    kProgram.usage_error("--square-pixels must be a positive number of pixels");
  if (trajectory_path.empty() == grid.empty())
    kProgram.usage_error("give exactly one of --trajectory FILE and --grid SPEC");
  if (out_path.empty()) kProgram.usage_error("-o OUT is required");

  std::vector<Readout> readouts;
  if (!grid.empty()) {  // the grid is part of the command line: its errors are usage errors
    try {
      readouts = grid_trajectory(grid);
    } catch (const std::exception& e) {
      kProgram.usage_error(e.what());
    }
  }

  carm::fit::OutputSet output("carm-export");
  try {
    output.input(model_path, "the model");
    if (!trajectory_path.empty()) output.input(trajectory_path, "the trajectory");
    output.output(out_path, "the export", "-o");
    output.check();
  } catch (const carm::fit::OutputPathError& e) {
    fail(2, e.what(), &output);
  }

  static carm_model model;  // ~20 kB: not on the stack
  carm_info info{};
  try {
    const std::vector<std::uint8_t> blob = carm::fit::read_file_bytes(model_path);
    std::size_t bad = 0;
    const carm_status s = carm_load(&model, blob.data(), blob.size(), &bad);
    if (s != CARM_OK)
      fail(3, model_path + ": not a valid .carm model: " + carm_status_name(s) +
                  " at byte offset " + std::to_string(bad), nullptr);
    if (carm_get_info(&model, &info) != CARM_OK) fail(3, model_path + ": not loaded", nullptr);
  } catch (const std::exception& e) {
    fail(3, std::string(e.what()) + " (the model file)", nullptr);
  }

  if (!trajectory_path.empty()) {
    try {
      readouts = read_trajectory_file(trajectory_path);
    } catch (const TrajectoryError& e) {
      fail(1, e.what(), nullptr);
    }
  }

  std::vector<ExportView> views;
  views.reserve(readouts.size());
  std::size_t flagged = 0;
  for (const Readout& r : readouts) {
    const std::string outside = domain_error(r, info);
    if (!outside.empty() && !extrapolate)
      fail(1, outside + " (the model's calibrated domain; --extrapolate exports it anyway, "
                        "flagged outside_domain)", nullptr);
    ExportView v;
    v.readout = r;
    const carm_status s = carm_eval(&model, r.alpha_deg, r.beta_deg, r.sid_mm, &v.pose);
    if (s != CARM_OK)
      fail(1, r.where + ": the model (" + std::string(kind_name(info.kind)) +
                  ") cannot answer: " + carm_status_name(s), nullptr);
    if ((v.pose.flags & CARM_FLAG_NOT_CALIBRATED_VIEW) && !extrapolate)
      fail(1, r.where + ": no calibrated view of this " + kind_name(info.kind) +
                  " model is near this orientation, so its intrinsics would be borrowed from "
                  "the nearest one; --extrapolate exports it anyway, flagged not_calibrated_view",
           nullptr);
    if (v.pose.flags & CARM_FLAG_OUTSIDE_DOMAIN && !extrapolate)
      fail(1, r.where + ": outside the model's calibrated domain (runtime flag)", nullptr);
    if (v.pose.flags) ++flagged;
    views.push_back(v);
  }

  ModelSummary summary;
  summary.path = model_path;
  summary.kind = kind_name(info.kind);
  summary.width = static_cast<int>(info.image_width);
  summary.height = static_cast<int>(info.image_height);
  summary.pixel_pitch_mm = info.pixel_pitch_mm;
  summary.readout = info.readout;
  std::string text;
  try {
    if (format == "csv") text = export_csv(views);
    else if (format == "json") text = export_json(views, summary);
    else if (format == "projtable") text = export_projtable(views, summary, table_date(info));
    else
      text = export_rtk(views, summary, square_pixels_px);
  } catch (const RtkRepresentationError& e) {
    fail(1, e.what(), nullptr);
  }

  try {
    output.lock();
    output.write(out_path, text);
    output.commit();
  } catch (const std::exception& e) {
    fail(1, e.what(), &output);
  }
  if (!quiet) {
    std::printf("%zu read-outs of %s (%s) exported as %s%s\n", views.size(), model_path.c_str(),
                summary.kind.c_str(), format.c_str(),
                flagged ? (", " + std::to_string(flagged) + " flagged (--extrapolate)").c_str() : "");
    std::printf("%s\n", output.written_line().c_str());
  }
  return 0;
}
