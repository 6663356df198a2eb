// carm-detect: X-ray images of the board (PNG/TIFF/DICOM files or folders) -> a dataset of
// labelled control points (docs/dataset-format.md), one view per image or DICOM frame.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <limits>
#include <opencv2/imgcodecs.hpp>
#include <string>
#include <vector>

#include "board/board.hpp"
#include "cli_options/cli_options.hpp"
#include "dataset/dataset.hpp"
#include "dataset/physical_ranges.hpp"
#include "detect/detect.hpp"
#include "imageio/imageio.hpp"
#include "util/option_range.hpp"
#include "util/output_set.hpp"

using namespace carm::fit;
namespace fs = std::filesystem;

namespace {

const char* kUsage =
    "usage: carm-detect [options] IMAGE|FOLDER ... -o DATASET.json\n"
    "Finds and labels the board's wire crossings in every image (PNG, TIFF, DICOM; every\n"
    "frame of a multi-frame DICOM is one view) and writes a dataset. The dataset and the\n"
    "overlays appear together or not at all, and none may replace an input (docs/usage.md).\n"
    "  -o, --out FILE       the dataset to write (required)\n"
    "  --phantom FILE       board JSON (default: the default board, docs/board.md)\n"
    "  --alpha DEG, --beta DEG, --sid MM\n"
    "                       angles/SID for files that lack the DICOM tags (all such files)\n"
    "  --angles-from FILE   take each image's angles/SID from the view of this dataset whose\n"
    "                       \"image\" has the same file name (e.g. carm-xray-sim's dataset.json)\n"
    "  --wire-width PX      projected wire width (default: estimated)\n"
    "  --wires-bright       wires brighter than the background (inverted display images)\n"
    "  --draw DIR           write an overlay PNG per view into DIR\n"
    "  --dewarp             image intensifier: fit and remove the distortion per view from\n"
    "                       the crossings (docs/detection.md); the dataset says \"dewarped\"\n"
    "  -h, --help           this text\n"
    "Exit status: 0 = dataset written, 1 = no view usable, an input error or a failed\n"
    "write, 2 = usage or a refused output path.\n";

const carm::cli::Program kCli{"carm-detect", kUsage};

// The overlay names of `files` in `dir`: one per view, "_fK" for the frames of a
// multi-frame DICOM (its header tells how many, without decoding the pixels).
std::vector<std::string> overlay_paths(const std::vector<std::string>& files,
                                       const std::string& dir) {
  std::vector<std::string> out;
  for (const std::string& f : files) {
    const int frames = is_dicom_file(f) ? std::max(1, read_dicom_meta(f).frames) : 1;
    for (int fr = 0; fr < frames; ++fr)
      out.push_back((fs::path(dir) / (fs::path(f).stem().string() +
                                      (frames > 1 ? "_f" + std::to_string(fr + 1) : "") +
                                      "_detect.png"))
                        .string());
  }
  return out;
}

void print_line(const std::string& s, void*) {
  std::printf("%s\n", s.c_str());
  std::fflush(stdout);
}

}  // namespace

int main(int argc, char** argv) {
  std::string out, phantom, draw, angles_from;
  std::vector<std::string> inputs;
  DetectGeometry geo{std::numeric_limits<double>::quiet_NaN(),
                     std::numeric_limits<double>::quiet_NaN(),
                     std::numeric_limits<double>::quiet_NaN()};
  DetectOptions opt;
  bool wire_width_given = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto val = [&]() -> std::string { return kCli.value(argc, argv, &i); };
    if (a == "-o" || a == "--out")
      out = val();
    else if (a == "--phantom")
      phantom = val();
    else if (a == "--alpha")
      geo.alpha_deg = kCli.number(a, val());
    else if (a == "--beta")
      geo.beta_deg = kCli.number(a, val());
    else if (a == "--sid")
      geo.sid_mm = kCli.number(a, val());
    else if (a == "--wire-width")
      opt.wire_width_px = kCli.number(a, val()), wire_width_given = true;
    else if (a == "--wires-bright")
      opt.wires_dark = false;
    else if (a == "--dewarp")
      opt.dewarp = true;
    else if (a == "--draw")
      draw = val();
    else if (a == "--angles-from")
      angles_from = val();
    else if (a == "-h" || a == "--help") {
      std::fputs(kUsage, stdout);
      return 0;
    } else if (!a.empty() && a[0] == '-')
      kCli.usage_error("unknown option \"" + a + "\"");
    else
      inputs.push_back(a);
  }
  if (out.empty()) kCli.usage_error("-o DATASET.json is required");
  // NaN: not given (the file's tags then); a given value must be physical.
  const auto given = [](double v, const std::string& err) { return std::isnan(v) ? "" : err; };
  for (const std::string& b :
       {given(geo.alpha_deg, range_error("--alpha", geo.alpha_deg, -kAlphaMaxAbsDeg,
                                         kAlphaMaxAbsDeg, "deg")),
        given(geo.beta_deg,
              range_error("--beta", geo.beta_deg, -kBetaMaxAbsDeg, kBetaMaxAbsDeg, "deg")),
        given(geo.sid_mm, range_error("--sid", geo.sid_mm, kSidMinMm, kSidMaxMm, "mm")),
        wire_width_given ? range_error("--wire-width", opt.wire_width_px, 0.5, 100, "px") : ""})
    if (!b.empty()) kCli.usage_error(b);
  if (inputs.empty()) kCli.usage_error("no image given");
  OutputSet output("carm-detect");
  try {
    opt.validate();
    std::vector<std::string> files;
    for (const std::string& in : inputs) {
      if (fs::is_directory(in)) {
        // Images told by content (.IMA, no extension); the other files named once.
        const ImageFolderListing listing = list_image_folder(in);
        const std::string skipped = skipped_files_line(in, listing);
        if (!skipped.empty()) std::fprintf(stderr, "carm-detect: %s\n", skipped.c_str());
        if (listing.images.empty())
          std::fprintf(stderr, "carm-detect: %s: no image files in the folder\n", in.c_str());
        files.insert(files.end(), listing.images.begin(), listing.images.end());
      } else if (fs::exists(in)) {
        files.push_back(in);
      } else {
        throw ImageError(in + ": no such file or folder");
      }
    }
    // Every output path is checked, and locked, before any work.
    for (const std::string& f : files) output.input(f, "the image");
    output.input(phantom, "the board file (--phantom)");
    output.input(angles_from, "the dataset (--angles-from)");
    output.output(out, "the dataset to write", "-o");
    std::vector<std::string> overlays;
    if (!draw.empty()) {
      output.folder(draw);
      overlays = overlay_paths(files, draw);
      for (const std::string& o : overlays) output.output(o, "the overlay", "--draw");
    }
    output.lock();
    const Board board = phantom.empty() ? default_board() : read_board(phantom);
    std::vector<DetectGeometry> geos(files.size(), geo);
    if (!angles_from.empty()) {
      const Dataset ref = read_dataset(angles_from);
      for (size_t i = 0; i < files.size(); ++i) {
        const std::string name = fs::path(files[i]).filename().string();
        bool found = false;
        for (const DatasetView& v : ref.views)
          if (!v.image.empty() && fs::path(v.image).filename().string() == name) {
            geos[i] = {v.alpha_deg, v.beta_deg, v.sid_mm};
            found = true;
            break;
          }
        if (!found)
          throw ImageError(files[i] + ": no view of " + angles_from +
                           " names this image; cannot take its angles");
      }
    }
    std::vector<ViewDetection> dets;
    Dataset d = detect_dataset(files, board, opt, geos, print_line, nullptr, &dets);
    if (!angles_from.empty() && d.pixel_spacing_mm == 0)
      d.pixel_spacing_mm = read_dataset(angles_from).pixel_spacing_mm;
    if (!draw.empty()) {
      size_t k = 0;
      for (const std::string& f : files)
        for (const cv::Mat& frame : read_image_frames(f, nullptr)) {
          if (k >= dets.size() || k >= overlays.size()) break;
          std::vector<unsigned char> png;
          if (!cv::imencode(".png", draw_detection(frame, dets[k]), png))
            throw ImageError(overlays[k] + ": cannot encode the overlay");
          output.write(overlays[k], png);
          ++k;
        }
      if (k != overlays.size())
        throw ImageError(draw + ": " + std::to_string(overlays.size()) + " views expected, " +
                         std::to_string(k) + " detected; no overlay written");
    }
    // Image paths relative to the dataset's folder, as the format asks.
    const fs::path base = fs::absolute(fs::path(out)).parent_path();
    for (DatasetView& v : d.views) v.image = fs::relative(fs::absolute(v.image), base).string();
    // Each warning on its own "carm-detect: FILE: ..." line: the views left out and why,
    // and tags the run went on without (an empty pitch tag).
    for (const std::string& w : d.warnings) std::fprintf(stderr, "carm-detect: %s\n", w.c_str());
    if (d.views.empty()) {
      std::fprintf(stderr, "carm-detect: no image had a usable board; %s\n",
                   output.written_line().c_str());
      return 1;
    }
    output.write(out, dataset_to_json(d, out));
    output.commit();
    std::printf("%s: %zu views, %zu left out\n%s\n", out.c_str(), d.views.size(),
                dets.size() - d.views.size(), output.written_line().c_str());
  } catch (const OutputPathError& e) {
    std::fprintf(stderr, "carm-detect: %s\n%s\n", e.what(), output.written_line().c_str());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "carm-detect: %s\n%s\n", e.what(), output.written_line().c_str());
    return 1;
  }
  return 0;
}
