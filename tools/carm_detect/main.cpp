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
#include "detect/detect.hpp"
#include "imageio/imageio.hpp"

using namespace carm::fit;
namespace fs = std::filesystem;

namespace {

const char* kUsage =
    "usage: carm-detect [options] IMAGE|FOLDER ... -o DATASET.json\n"
    "Finds and labels the board's wire crossings in every image (PNG, TIFF, DICOM; every\n"
    "frame of a multi-frame DICOM is one view) and writes a dataset (atomic write).\n"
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
    "Exit status: 0 = dataset written, 1 = no view usable or an input error, 2 = usage.\n";

const carm::cli::Program kCli{"carm-detect", kUsage};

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
      opt.wire_width_px = kCli.number(a, val());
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
  if (inputs.empty()) kCli.usage_error("no image given");
  try {
    opt.validate();
    std::vector<std::string> files;
    for (const std::string& in : inputs) {
      if (fs::is_directory(in)) {
        std::vector<std::string> found;
        for (const auto& e : fs::directory_iterator(in))
          if (e.is_regular_file() && has_image_file_name(e.path().string()))
            found.push_back(e.path().string());
        std::sort(found.begin(), found.end());
        if (found.empty())
          std::fprintf(stderr, "carm-detect: %s: no image files in the folder\n", in.c_str());
        files.insert(files.end(), found.begin(), found.end());
      } else if (fs::exists(in)) {
        files.push_back(in);
      } else {
        throw ImageError(in + ": no such file or folder");
      }
    }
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
      fs::create_directories(draw);
      size_t k = 0;
      for (const std::string& f : files) {
        std::vector<cv::Mat> frames = read_image_frames(f, nullptr);
        for (size_t fr = 0; fr < frames.size() && k < dets.size(); ++fr, ++k) {
          const std::string name = fs::path(f).stem().string() +
                                   (frames.size() > 1 ? "_f" + std::to_string(fr + 1) : "") +
                                   "_detect.png";
          const fs::path dst = fs::path(draw) / name, tmp = fs::path(draw) / (name + ".tmp.png");
          if (!cv::imwrite(tmp.string(), draw_detection(frames[fr], dets[k])))
            throw ImageError(tmp.string() + ": cannot write the overlay");
          fs::rename(tmp, dst);
        }
      }
    }
    // Image paths relative to the dataset's folder, as the format asks.
    const fs::path base = fs::absolute(fs::path(out)).parent_path();
    for (DatasetView& v : d.views) v.image = fs::relative(fs::absolute(v.image), base).string();
    if (d.views.empty()) {
      std::fprintf(stderr, "carm-detect: no image had a usable board; nothing written\n");
      return 1;
    }
    write_dataset(d, out);
    std::printf("wrote %s: %zu views, %zu left out\n", out.c_str(), d.views.size(),
                d.warnings.size());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "carm-detect: %s\n", e.what());
    return 1;
  }
  return 0;
}
