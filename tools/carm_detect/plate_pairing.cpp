#include "plate_pairing.hpp"

#include <cmath>
#include <filesystem>

#include "imageio/imageio.hpp"
#include "util/decimals.hpp"

namespace carm::fit {

namespace fs = std::filesystem;

namespace {

struct Tags {
  bool known = false;
  double alpha = 0, beta = 0, sid = 0;
};

// A file's geometry: the given values, the rest from its DICOM header.
Tags tags_of(const std::string& path, const DetectGeometry* given) {
  Tags t;
  double a = given ? given->alpha_deg : NAN, b = given ? given->beta_deg : NAN,
         s = given ? given->sid_mm : NAN;
  if ((std::isnan(a) || std::isnan(b) || std::isnan(s)) && is_dicom_file(path)) {
    const ImageMeta m = read_dicom_meta(path);
    if (std::isnan(a) && m.has_alpha) a = m.alpha_deg;
    if (std::isnan(b) && m.has_beta) b = m.beta_deg;
    if (std::isnan(s) && m.has_sid) s = m.sid_mm;
  }
  t.known = !std::isnan(a) && !std::isnan(b) && !std::isnan(s);
  t.alpha = a, t.beta = b, t.sid = s;
  return t;
}

std::string describe(const Tags& t) {
  return "alpha " + decimals(t.alpha, 2) + ", beta " + decimals(t.beta, 2) + ", SID " +
         decimals(t.sid, 1);
}

}  // namespace

PlatePairing pair_plate_images(const std::vector<std::string>& files,
                               const std::vector<DetectGeometry>& geos, const std::string& dir,
                               const Tolerances& tol) {
  if (!fs::is_directory(dir)) throw ImageError(dir + ": --dewarp-images: not a folder");
  const ImageFolderListing listing = list_image_folder(dir);
  if (listing.images.empty())
    throw ImageError(dir + ": --dewarp-images: no image files in the folder");
  std::vector<Tags> plate_tags;
  for (const std::string& p : listing.images) plate_tags.push_back(tags_of(p, nullptr));
  PlatePairing out;
  auto use = [&](size_t k) {
    for (size_t u = 0; u < out.plate_images.size(); ++u)
      if (out.plate_images[u] == listing.images[k]) return int(u);
    out.plate_images.push_back(listing.images[k]);
    return int(out.plate_images.size() - 1);
  };
  for (size_t i = 0; i < files.size(); ++i) {
    const std::string name = fs::path(files[i]).filename().string();
    int found = -1;
    for (size_t k = 0; k < listing.images.size() && found < 0; ++k)
      if (fs::path(listing.images[k]).filename().string() == name) found = use(k);
    if (found < 0) {
      const Tags t = tags_of(files[i], i < geos.size() ? &geos[i] : nullptr);
      if (!t.known)
        throw ImageError(files[i] + ": no plate image " + (fs::path(dir) / name).string() +
                         ", and no alpha/beta/SID to match one by: give the plate image the "
                         "same file name, or use DICOM files with the angle tags");
      std::vector<size_t> match;
      for (size_t k = 0; k < plate_tags.size(); ++k) {
        const Tags& p = plate_tags[k];
        if (p.known && std::abs(p.alpha - t.alpha) <= tol.view_match_deg &&
            std::abs(p.beta - t.beta) <= tol.view_match_deg &&
            std::abs(p.sid - t.sid) <= tol.view_match_mm)
          match.push_back(k);
      }
      if (match.size() != 1)
        throw ImageError(files[i] + " (" + describe(t) + "): " +
                         (match.empty() ? std::string("no plate image in ") + dir +
                                              " was taken at this position"
                                        : std::to_string(match.size()) + " plate images in " +
                                              dir + " match this position") +
                         " (within " + decimals(tol.view_match_deg, 2) + " deg, " +
                         decimals(tol.view_match_mm, 1) + " mm); pair them by file name");
      found = use(match[0]);
    }
    out.plate_of_file.push_back(found);
  }
  return out;
}

}  // namespace carm::fit
