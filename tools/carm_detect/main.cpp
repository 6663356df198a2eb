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
#include "angles_from.hpp"
#include "dataset/dataset.hpp"
#include "dataset/dataset_json.hpp"
#include "dataset/physical_ranges.hpp"
#include "detect/detect.hpp"
#include "detect/plate_image_dewarp.hpp"
#include "detect_options/detect_options.hpp"
#include "imageio/imageio.hpp"
#include "plate_pairing.hpp"
#include "util/option_range.hpp"
#include "util/output_set.hpp"

using namespace carm::fit;
namespace fs = std::filesystem;

namespace {

const std::string kUsage = std::string(
    "usage: carm-detect [options] IMAGE|FOLDER ... -o DATASET.json\n"
    "Finds and labels the board's wire crossings in every image (PNG, TIFF, DICOM; every\n"
    "frame of a multi-frame DICOM is one view) and writes a dataset. The dataset and the\n"
    "overlays appear together or not at all, and none may replace an input (docs/usage.md).\n"
    "  -o, --out FILE       the dataset to write (required)\n"
    "  --phantom FILE       board JSON, or a bead plate or 3-D bead phantom (carm-beads;\n"
    "                       default: the default board, docs/board.md)\n"
    "  --alpha DEG, --beta DEG, --sid MM\n"
    "                       angles/SID for files that lack the DICOM tags (all such files)\n"
    "  --angles-from FILE   take each image's angles/SID from the view of this dataset whose\n"
    "                       \"image\" has the same file name: carm-xray-sim's dataset.json,\n"
    "                       or an image-only dataset (views with \"image\" and angles only)\n"
    "  --draw DIR           write an overlay PNG per view into DIR\n"
    "  --dewarp-plate FILE  the dewarp plate (carm-dewarp-plate JSON, docs/board.md): each\n"
    "                       view is undistorted by the plate image of its position, a\n"
    "                       polynomial whose degree is chosen by cross-validation\n"
    "  --dewarp-images DIR  the plate images: DIR/NAME for the image NAME, else the one\n"
    "                       whose DICOM alpha/beta/SID match (docs/detection.md)\n") +
    detect_options_usage(23) +
    "  -h, --help           this text\n"
    "Exit status: 0 = dataset written, 1 = no view usable, an input error or a failed\n"
    "write, 2 = usage or a refused output path.\n";

const carm::cli::Program kCli{"carm-detect", kUsage.c_str()};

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
  std::string out, phantom, draw, angles_from, plate_path, plate_dir;
  std::vector<std::string> inputs;
  DetectGeometry geo{std::numeric_limits<double>::quiet_NaN(),
                     std::numeric_limits<double>::quiet_NaN(),
                     std::numeric_limits<double>::quiet_NaN()};
  DetectOptions opt;
  const std::vector<std::string> args(argv, argv + argc);
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto val = [&]() -> std::string { return kCli.value(argc, argv, &i); };
    std::size_t k = std::size_t(i);
    bool detect_option = false;
    try {
      detect_option = parse_detect_option(args, &k, &opt);
    } catch (const DetectOptionError& e) {
      kCli.usage_error(e.what());
    }
    if (detect_option)
      i = int(k);
    else if (a == "-o" || a == "--out")
      out = val();
    else if (a == "--phantom")
      phantom = val();
    else if (a == "--alpha")
      geo.alpha_deg = kCli.number(a, val());
    else if (a == "--beta")
      geo.beta_deg = kCli.number(a, val());
    else if (a == "--sid")
      geo.sid_mm = kCli.number(a, val());
    else if (a == "--draw")
      draw = val();
    else if (a == "--angles-from")
      angles_from = val();
    else if (a == "--dewarp-plate")
      plate_path = val();
    else if (a == "--dewarp-images")
      plate_dir = val();
    else if (a == "-h" || a == "--help") {
      std::fputs(kUsage.c_str(), stdout);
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
        given(geo.sid_mm, range_error("--sid", geo.sid_mm, kSidMinMm, kSidMaxMm, "mm"))})
    if (!b.empty()) kCli.usage_error(b);
  if (inputs.empty()) kCli.usage_error("no image given");
  if (plate_path.empty() != plate_dir.empty())
    kCli.usage_error("--dewarp-plate FILE and --dewarp-images DIR go together");
  if (!plate_path.empty() && opt.dewarp)
    kCli.usage_error("--dewarp and --dewarp-plate: one dewarp at a time (the plate's is the stronger)");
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
    output.input(plate_path, "the dewarp plate (--dewarp-plate)");
    if (!plate_dir.empty() && fs::is_directory(plate_dir))
      for (const std::string& f : list_image_folder(plate_dir).images)
        output.input(f, "the plate image (--dewarp-images)");
    output.output(out, "the dataset to write", "-o");
    std::vector<std::string> overlays;
    if (!draw.empty()) {
      output.folder(draw);
      overlays = overlay_paths(files, draw);
      for (const std::string& o : overlays) output.output(o, "the overlay", "--draw");
    }
    output.lock();
    const Phantom board = phantom.empty() ? Phantom(default_board()) : read_phantom(phantom);
    std::vector<DetectGeometry> geos(files.size(), geo);
    AnglesSource ref;
    if (!angles_from.empty()) {
      ref = read_angles_source(angles_from);
      for (size_t i = 0; i < files.size(); ++i) {
        const std::string name = fs::path(files[i]).filename().string();
        bool found = false;
        for (const ViewAngles& v : ref.views)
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
    // A 3-D bead phantom's labeller needs the pitch of files that do not carry it (PNG).
    if (!angles_from.empty() && opt.pixel_pitch_mm == 0) opt.pixel_pitch_mm = ref.pixel_spacing_mm;
    // The plate dewarp of each position, fitted once per plate image (addresses kept:
    // the geometries point into `plates`).
    PlatePairing pairing;
    std::vector<PlateImageDewarp> plates;
    if (!plate_path.empty()) {
      const DewarpPlate plate = read_dewarp_plate(plate_path);
      pairing = pair_plate_images(files, geos, plate_dir);
      plates.reserve(pairing.plate_images.size());
      for (size_t k = 0; k < pairing.plate_images.size(); ++k) {
        const std::string& pi = pairing.plate_images[k];
        plates.push_back(dewarp_from_plate_image(read_image_frames(pi, nullptr).at(0), plate));
        const PlateImageDewarp& r = plates.back();
        char buf[400];
        if (r.ok)
          std::snprintf(buf, sizeof buf,
                        "plate %zu/%zu %s: %zu blobs, %d labelled, degree %d, CV %.3f px "
                        "(one affine map: %.2f px), %d outliers, field %.0f%%",
                        k + 1, pairing.plate_images.size(), pi.c_str(), r.blobs.blobs.size(),
                        r.labels.n_labelled, r.fit.dewarp.degree, r.fit.cv_rms_px_chosen,
                        r.fit.affine_rms_px, r.fit.n_points - r.fit.n_inliers,
                        100 * r.fit.field_fraction);
        else
          std::snprintf(buf, sizeof buf, "plate %zu/%zu %s: refused: %s", k + 1,
                        pairing.plate_images.size(), pi.c_str(), r.reason.c_str());
        print_line(buf, nullptr);
      }
      for (size_t i = 0; i < files.size(); ++i) geos[i].plate_dewarp = &plates[pairing.plate_of_file[i]].fit;
    }
    std::vector<ViewDetection> dets;
    Dataset d = detect_dataset(files, board, opt, geos, print_line, nullptr, &dets);
    if (!angles_from.empty() && d.pixel_spacing_mm == 0)
      d.pixel_spacing_mm = ref.pixel_spacing_mm;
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
    auto relative = [&](const std::string& p) { return fs::relative(fs::absolute(p), base).string(); };
    for (DatasetView& v : d.views) {
      if (!plate_path.empty())
        for (size_t i = 0; i < files.size(); ++i)
          if (files[i] == v.image) {
            const int k = pairing.plate_of_file[i];
            const PlateDewarpResult& f = plates[k].fit;
            v.dewarp = {"plate", relative(plate_path), relative(pairing.plate_images[k]),
                        f.dewarp.degree, f.cv_rms_px_chosen, f.n_inliers};
          }
      v.image = relative(v.image);
    }
    // Each warning on its own "carm-detect: FILE: ..." line: the views left out and why,
    // and tags the run went on without (an empty pitch tag).
    for (const std::string& w : d.warnings) std::fprintf(stderr, "carm-detect: %s\n", w.c_str());
    if (d.views.empty()) {
      std::fprintf(stderr, "carm-detect: %s\n%s\n", refusal_summary(dets, opt).c_str(),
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
