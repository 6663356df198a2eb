// require_geometry and require_geometry_all (imageio.hpp): whether each image's alpha, beta
// and SID are usable, from its tags or supplied values, and one message that names every
// unusable tag by its state. A PNG, TIFF or PNM file has no tags: its message says so and
// names no DICOM tag.
#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <map>
#include <string>
#include <vector>

#include "imageio/image_header.hpp"
#include "imageio/imageio.hpp"

namespace carm::fit {

namespace {

// One of the three values a view needs. `label` is the tag's name as meta_of gives it,
// for a meta that did not come from a file.
struct Need {
  double supplied;
  bool* has;
  double* value;
  const TagReading* tag;
  const char* label;
  const char* name;   // in plain words, for files without tags
  const char* flag;   // carm-detect's option
  const char* field;  // the dataset view's key
};

// What is still unusable in one file after the supplied values are applied.
struct Gaps {
  std::vector<std::string> problems;  // DICOM: "(0018,1510) PositionerPrimaryAngle: present but empty"
  std::vector<const Need*> needed;    // the values still missing, in alpha, beta, SID order
  bool bad_spacing = false;
};

constexpr int kMaxNamesPerGroup = 3;

std::string state_text(const TagReading& t) {
  switch (t.status) {
    case TagStatus::empty: return "present but empty";
    case TagStatus::invalid: return "present but invalid: " + t.detail;
    default: return "missing";
  }
}

// Applies `ov` to `m` and lists what is still unusable. `needs` must outlive the result.
Gaps find_gaps(ImageMeta* m, const GeometryOverride& ov, Need (&needs)[3]) {
  needs[0] = {ov.alpha_deg, &m->has_alpha, &m->alpha_deg, &m->alpha_tag,
              "(0018,1510) PositionerPrimaryAngle", "alpha", "--alpha DEG", "\"alpha_deg\""};
  needs[1] = {ov.beta_deg, &m->has_beta, &m->beta_deg, &m->beta_tag,
              "(0018,1511) PositionerSecondaryAngle", "beta", "--beta DEG", "\"beta_deg\""};
  needs[2] = {ov.sid_mm, &m->has_sid, &m->sid_mm, &m->sid_tag,
              "(0018,1110) DistanceSourceToDetector", "SID", "--sid MM", "\"sid_mm\""};
  Gaps g;
  for (Need& n : needs) {
    if (!std::isnan(n.supplied)) {  // a supplied value replaces the tag, whatever it held
      *n.value = n.supplied;
      *n.has = true;
    }
    if (*n.has) continue;
    g.needed.push_back(&n);
    if (m->is_dicom)
      g.problems.push_back((n.tag->tag.empty() ? n.label : n.tag->tag) + ": " + state_text(*n.tag));
  }
  // A pitch tag that holds nonsense is named too: the dataset would carry it silently.
  g.bad_spacing = m->spacing_tag.status == TagStatus::invalid;
  if (g.bad_spacing) g.problems.push_back(m->spacing_tag.tag + ": " + state_text(m->spacing_tag));
  return g;
}

std::string joined(const std::vector<const Need*>& needed, const char* Need::*what) {
  std::string s;
  for (std::size_t i = 0; i < needed.size(); ++i) s += (i ? ", " : "") + std::string(needed[i]->*what);
  return s;
}

// "; supply the values (carm-detect --alpha DEG, --sid MM or --angles-from DATASET.json; or
// "alpha_deg", "sid_mm" in a dataset view naming THE_IMAGE)" and the pitch advice.
std::string what_to_do(const std::vector<const Need*>& needed, bool bad_spacing,
                       const char* the_image) {
  std::string s;
  if (!needed.empty())
    s += "; supply the value" + std::string(needed.size() > 1 ? "s" : "") + " (carm-detect " +
         joined(needed, &Need::flag) + " or --angles-from DATASET.json; or " +
         joined(needed, &Need::field) + " in a dataset view naming " + the_image + ")";
  if (bad_spacing)
    s += std::string(needed.empty() ? "; " : "; and ") +
         "correct the console's pixel spacing export (carm takes the pitch only from the tag)";
  return s;
}

// "3 files (a, b, c)", "5 files (a, b, c and 2 more)".
std::string count_and_names(const std::vector<std::string>& f) {
  std::string s = std::to_string(f.size()) + (f.size() == 1 ? " file (" : " files (");
  for (std::size_t j = 0; j < f.size() && j < std::size_t(kMaxNamesPerGroup); ++j)
    s += (j ? ", " : "") + f[j];
  if (f.size() > std::size_t(kMaxNamesPerGroup))
    s += " and " + std::to_string(f.size() - kMaxNamesPerGroup) + " more";
  return s + ")";
}

std::string no_tags_text(const ImageMeta& m) {
  return std::string(m.format.empty() ? "this" : "a " + m.format) +
         " file carries no acquisition geometry (it has no DICOM tags)";
}

// The header of a file, as read_image_frames would give it, without decoding pixels.
ImageMeta header_of(const std::string& path) {
  const ImageFormat f = sniff_image_format(path);
  if (f == ImageFormat::dicom) return read_dicom_meta(path);
  ImageMeta m;
  m.format = image_format_name(f);
  return m;
}

}  // namespace

GeometryOverride::GeometryOverride()
    : alpha_deg(std::numeric_limits<double>::quiet_NaN()),
      beta_deg(std::numeric_limits<double>::quiet_NaN()),
      sid_mm(std::numeric_limits<double>::quiet_NaN()) {}

void require_geometry(ImageMeta* m, const std::string& path, const GeometryOverride& ov) {
  Need needs[3];
  const Gaps g = find_gaps(m, ov, needs);
  if (g.needed.empty() && !g.bad_spacing) return;
  std::string msg = path + ": ";
  if (!m->is_dicom)
    msg += no_tags_text(*m) + ": " + joined(g.needed, &Need::name) + " unknown";
  for (std::size_t i = 0; i < g.problems.size(); ++i) msg += (i ? "; " : "") + g.problems[i];
  throw ImageError(msg + what_to_do(g.needed, g.bad_spacing, "this image"));
}

void require_geometry_all(const std::vector<std::string>& paths,
                          const std::vector<GeometryOverride>& ov) {
  auto override_of = [&](std::size_t i) { return i < ov.size() ? ov[i] : GeometryOverride(); };
  // Problems grouped by tag and state, in order of first appearance, each with its files;
  // an invalid value's detail is quoted from its first file.
  std::vector<std::string> order;
  std::map<std::string, std::vector<std::string>> files_of;
  std::map<std::string, std::string> first_detail;
  bool needed[3] = {false, false, false}, bad_spacing = false;
  std::vector<std::size_t> bad;
  for (std::size_t i = 0; i < paths.size(); ++i) {
    // A file that is not read (JPEG, not an image, not there) is left to the reader, which
    // names why; it is never asked for its geometry.
    if (!unsupported_reason(sniff_image_format(paths[i])).empty()) continue;
    ImageMeta m = header_of(paths[i]);
    Need needs[3];
    const Gaps g = find_gaps(&m, override_of(i), needs);
    if (g.needed.empty() && !g.bad_spacing) continue;
    bad.push_back(i);
    std::vector<std::string> problems = g.problems;
    if (!m.is_dicom) problems = {no_tags_text(m) + ": " + joined(g.needed, &Need::name) + " unknown"};
    for (std::string p : problems) {
      const std::string invalid = ": present but invalid";
      if (const std::size_t at = p.find(invalid); at != std::string::npos) {
        const std::string key = p.substr(0, at + invalid.size());
        first_detail.emplace(key, p.substr(at + invalid.size() + 2));
        p = key;
      }
      if (files_of[p].empty()) order.push_back(p);
      files_of[p].push_back(paths[i]);
    }
    for (const Need* n : g.needed) needed[n - needs] = true;
    bad_spacing = bad_spacing || g.bad_spacing;
  }
  if (bad.empty()) return;
  if (bad.size() == 1) {  // one file: its own message, as require_geometry words it
    ImageMeta m = header_of(paths[bad[0]]);
    require_geometry(&m, paths[bad[0]], override_of(bad[0]));
  }
  std::string msg = std::to_string(bad.size()) + " of " + std::to_string(paths.size()) +
                    " images lack a usable acquisition geometry: ";
  for (std::size_t k = 0; k < order.size(); ++k) {
    const std::vector<std::string>& f = files_of[order[k]];
    const auto d = first_detail.find(order[k]);
    msg += (k ? "; " : "") + order[k] + (d == first_detail.end() ? "" : " (first: " + d->second + ")") +
           " in " + count_and_names(f);
  }
  // The values some file still needs, in alpha, beta, SID order.
  ImageMeta scratch;
  Need all[3];
  find_gaps(&scratch, GeometryOverride(), all);
  std::vector<const Need*> still;
  for (int k = 0; k < 3; ++k)
    if (needed[k]) still.push_back(&all[k]);
  throw ImageError(msg + what_to_do(still, bad_spacing, "each image"));
}

namespace {

constexpr const char* kFlipTag = "(0018,7034) FieldOfViewHorizontalFlip";
constexpr const char* kRotationTag = "(0018,7032) FieldOfViewRotation";

// One file's read-out from its tags, and the words that say where it came from. Throws
// ImageError for a value carm cannot take.
struct TagReadout {
  Readout readout = Readout::Proper;
  std::string source;  // "(0018,7034) FieldOfViewHorizontalFlip YES"; "" when no tag said
};

TagReadout readout_of_tags(const ImageMeta& m, const std::string& path) {
  TagReadout r;
  std::string flip = m.fov_flip;
  std::transform(flip.begin(), flip.end(), flip.begin(),
                 [](unsigned char c) { return char(std::toupper(c)); });
  if (flip == "YES") {
    r.readout = Readout::MirroredU;
    r.source = std::string(kFlipTag) + " YES";
  } else if (flip == "NO") {
    r.source = std::string(kFlipTag) + " NO";
  } else if (!flip.empty()) {
    throw ImageError(path + ": " + kFlipTag + ": present but invalid: \"" + m.fov_flip +
                     "\" (expected YES or NO); give the read-out with --readout " +
                     "proper|mirrored-u|mirrored-v");
  }
  if (!m.fov_rotation.empty()) {
    char* end = nullptr;
    const double deg = std::strtod(m.fov_rotation.c_str(), &end);
    const double turn = std::isfinite(deg) ? std::fmod(std::fmod(deg, 360.0) + 360.0, 360.0) : -1;
    if (end == m.fov_rotation.c_str() || *end != '\0' || !(turn == 0 || turn == 180))
      throw ImageError(
          path + ": " + kRotationTag + ": \"" + m.fov_rotation +
          "\" deg: carm takes an image turned by 0 or 180 deg only (a half turn, which the "
          "fit absorbs); a quarter turn swaps the image axes, which no read-out declaration "
          "expresses: export the images unrotated (the console's display rotation off)");
    if (turn == 180) r.source += (r.source.empty() ? "" : ", ") + std::string(kRotationTag) + " 180";
  }
  return r;
}

}  // namespace

Readout run_readout(const std::vector<std::string>& paths, const Readout* option,
                    std::vector<std::string>* notes) {
  // The first file of each read-out the tags declare, in order of appearance.
  std::vector<std::pair<Readout, std::string>> first;  // read-out, "PATH (source)"
  std::map<Readout, std::size_t> count;
  std::map<Readout, bool> tagged;  // some file says it with a tag (not only by having none)
  for (const std::string& path : paths) {
    if (!unsupported_reason(sniff_image_format(path)).empty()) continue;  // the reader says why
    const ImageMeta m = header_of(path);
    if (!m.is_dicom) continue;  // no tags: declares nothing
    TagReadout t;
    try {
      t = readout_of_tags(m, path);
    } catch (const ImageError& e) {
      if (!option) throw;
      if (notes) notes->push_back(std::string(e.what()) + " (ignored: --readout given)");
      continue;
    }
    tagged[t.readout] = tagged[t.readout] || !t.source.empty();
    if (count[t.readout]++ == 0)
      first.emplace_back(t.readout, path + " (" + (t.source.empty() ? "no flip tag" : t.source) + ")");
  }
  auto listing = [&] {
    std::string s;
    for (std::size_t k = 0; k < first.size(); ++k)
      s += std::string(k ? "; " : "") + readout_name(first[k].first) + " in " +
           std::to_string(count[first[k].first]) + " (first " + first[k].second + ")";
    return s;
  };
  if (option) {
    for (const auto& f : first)
      if (f.first != *option && tagged[f.first] && notes) {
        notes->push_back(std::string("--readout ") + readout_name(*option) +
                         " overrides the images' tags, which say: " + listing());
        break;
      }
    return *option;
  }
  if (first.size() > 1)
    throw ImageError("the images of this run disagree on the detector read-out: " + listing() +
                     "; export every image alike, or give the read-out with --readout "
                     "proper|mirrored-u|mirrored-v");
  return first.empty() ? Readout::Proper : first[0].first;
}

std::string empty_spacing_warning(const std::vector<std::string>& paths, const std::string& tag,
                                  std::size_t n_images) {
  return tag + ": present but empty in " + count_and_names(paths) + " of " +
         std::to_string(n_images) + " images; no pixel pitch taken from " +
         (paths.size() == 1 ? "it" : "them");
}

}  // namespace carm::fit
