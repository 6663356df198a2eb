// The C++ reader: section 4 of docs/blob-format.md, in its order. Every count is checked
// before it sizes anything, and nothing is returned unless the whole file is valid.
#include <cmath>
#include <cstring>
#include <map>
#include <tuple>

#include "blob/blob_internal.hpp"
#include "util/decimals.hpp"  // exact_text

namespace carm::fit {

using namespace blob_detail;

namespace {

[[noreturn]] void bad(std::size_t offset, const std::string& field, const std::string& why) {
  throw BlobError("invalid carm blob: byte " + std::to_string(offset) + " (" + field + "): " + why,
                  offset, field);
}


// Reads at absolute offsets of a buffer whose bounds the framing checks have proven.
class Bytes {
 public:
  Bytes(const std::uint8_t* p, std::size_t n) : p_(p), n_(n) {}
  std::uint16_t u16(std::size_t o) const {
    return static_cast<std::uint16_t>(p_[o] | (p_[o + 1] << 8));
  }
  std::uint32_t u32(std::size_t o) const {
    return std::uint32_t{p_[o]} | (std::uint32_t{p_[o + 1]} << 8) |
           (std::uint32_t{p_[o + 2]} << 16) | (std::uint32_t{p_[o + 3]} << 24);
  }
  std::uint64_t u64(std::size_t o) const {
    return std::uint64_t{u32(o)} | (std::uint64_t{u32(o + 4)} << 32);
  }
  double f64_raw(std::size_t o) const {
    const std::uint64_t bits = u64(o);
    double v;
    std::memcpy(&v, &bits, sizeof v);
    return v;
  }
  double f64(std::size_t o, const std::string& field) const {
    const double v = f64_raw(o);
    if (!std::isfinite(v)) bad(o, field, "must be finite, is " + exact_text(v));
    return v;
  }
  double angle(std::size_t o, const std::string& field) const {
    const double v = f64(o, field);
    if (!(std::fabs(v) <= kMaxAngleDeg))
      bad(o, field,
          "must be within +-" + exact_text(kMaxAngleDeg) + " degrees, is " + exact_text(v));
    return v;
  }
  double positive(std::size_t o, const std::string& field) const {
    const double v = f64(o, field);
    if (!(v > 0)) bad(o, field, "must be > 0, is " + exact_text(v));
    return v;
  }
  Vec3 vec3(std::size_t o, const std::string& field) const {
    Vec3 v;
    for (int i = 0; i < 3; ++i) v[i] = f64(o + 8 * i, field + "[" + std::to_string(i) + "]");
    return v;
  }
  Mat3 rotation(std::size_t o, const std::string& field) const {
    Mat3 R;
    for (int i = 0; i < 9; ++i)
      R(i / 3, i % 3) = f64(o + 8 * i, field + "[" + std::to_string(i) + "]");
    const double err = orthonormality_error(R);
    if (err > kRotationTol)
      bad(o, field, "is not orthonormal (max |R^T R - I| = " + exact_text(err) + ")");
    if (!(R.determinant() > 0)) bad(o, field, "has det <= 0 (a reflection)");
    return R;
  }
  void zero_u32(std::size_t o, const std::string& field) const {
    if (u32(o) != 0) bad(o, field, "reserved, must be 0");
  }
  const std::uint8_t* at(std::size_t o) const { return p_ + o; }
  std::size_t size() const { return n_; }

 private:
  const std::uint8_t* p_;
  std::size_t n_;
};

struct Section {
  std::size_t header_offset = 0, payload = 0;  // absolute offsets
  std::uint32_t size = 0;
};

void expect_size(const Section& s, const char* tag, std::size_t want) {
  if (s.size != want)
    bad(s.header_offset + 8, std::string(tag) + ".payload_size",
        "is " + std::to_string(s.size) + ", its counts imply " + std::to_string(want));
}

}  // namespace

Model decode_blob(const std::uint8_t* data, std::size_t n) {
  // 1. Header.
  if (data == nullptr || n < kHeaderSize + kCrcSize + 4)
    bad(0, "file_size", "a blob has at least 32 bytes, got " + std::to_string(n));
  const Bytes b(data, n);
  if (std::memcmp(data, kMagic, sizeof kMagic) != 0) bad(0, "magic", "not a carm blob (bad magic)");
  if (b.u16(8) != kBlobVersionMajor)
    bad(8, "version_major",
        "is " + std::to_string(b.u16(8)) + "; this reader reads version 1 only");
  if (b.u32(12) != n)
    bad(12, "file_size",
        "header says " + std::to_string(b.u32(12)) + " bytes, got " + std::to_string(n) +
            " (truncated or padded file)");
  // 2. CRC before anything else is interpreted.
  const std::uint32_t crc = crc32(data, n - kCrcSize);
  if (b.u32(n - kCrcSize) != crc)
    bad(n - kCrcSize, "crc32", "does not match the contents (corrupt file)");
  // 3. Framing.
  const std::uint32_t count = b.u32(16);
  if (count < 1 || count > kMaxSections)
    bad(16, "section_count", "must be 1 .. 64, is " + std::to_string(count));
  b.zero_u32(20, "reserved");

  struct Known {
    const char* tag;
    bool critical;
  };
  static const Known kKnown[] = {{"MODL", true}, {"KINE", true}, {"INTR", true}, {"PPOL", true},
                                 {"DOMN", true}, {"VIEW", true}, {"META", false},
                                 {"FLEX", true}};
  std::map<std::string, Section> found;
  std::map<std::string, bool> seen;  // every tag, known or skipped
  std::size_t pos = kHeaderSize;
  const std::size_t end = n - kCrcSize;
  for (std::uint32_t i = 0; i < count; ++i) {
    if (end - pos < kSectionHeaderSize)
      bad(pos, "section header", "section " + std::to_string(i) + " runs past the CRC");
    for (std::size_t j = 0; j < 4; ++j)
      if (!is_tag_byte(*b.at(pos + j)))
        bad(pos + j, "tag", "byte " + std::to_string(*b.at(pos + j)) +
                                " is not printable ASCII (0x20 .. 0x7E)");
    const std::string tag(reinterpret_cast<const char*>(b.at(pos)), 4);
    const std::uint32_t flags = b.u32(pos + 4), size = b.u32(pos + 8);
    if (flags & ~kCriticalBit) bad(pos + 4, tag + ".flags", "reserved bits are set");
    b.zero_u32(pos + 12, tag + ".reserved");
    if (size > end - pos - kSectionHeaderSize)
      bad(pos + 8, tag + ".payload_size", "runs past the CRC");
    if (i == 0 && tag != "MODL") bad(pos, "tag", "the first section must be MODL");
    if (seen[tag]) bad(pos, "tag", "section '" + tag + "' appears twice");
    seen[tag] = true;
    const Known* known = nullptr;
    for (const Known& k : kKnown)
      if (tag == k.tag) known = &k;
    const bool critical = flags & kCriticalBit;
    if (known) {
      if (critical != known->critical)
        bad(pos + 4, tag + ".flags",
            std::string("critical bit must be ") + (known->critical ? "set" : "clear"));
      found[tag] = Section{pos, pos + kSectionHeaderSize, size};
    } else if (critical) {
      bad(pos, "tag",
          "unknown critical section '" + tag + "': written by a newer carm; update the reader");
    }
    pos += kSectionHeaderSize + size;
  }
  if (pos != end) bad(pos, "section_count", "sections do not fill the file up to the CRC");

  // 4. MODL, then the sections its kind requires.
  const Section& modl = found.at("MODL");
  expect_size(modl, "MODL", kModlSize);
  std::size_t o = modl.payload;
  Model m;
  const std::uint32_t kind = b.u32(o);
  if (!valid_kind(kind)) bad(o, "MODL.model_kind", "must be 1 .. 6, is " + std::to_string(kind));
  m.kind = static_cast<ModelKind>(kind);
  m.flags = b.u32(o + 4);
  if (m.flags & ~(kModelDewarped | kModelMirroredU | kModelMirroredV))
    bad(o + 4, "MODL.flags", "reserved bits are set");
  if ((m.flags & kModelMirroredU) && (m.flags & kModelMirroredV))
    bad(o + 4, "MODL.flags", "mirrored in u and in v (a half turn) is not allowed");
  m.image_width = b.u32(o + 8);
  const std::string side_range = "must be 1 .. " + std::to_string(kBlobMaxImageSide);
  if (m.image_width < 1 || m.image_width > kBlobMaxImageSide)
    bad(o + 8, "MODL.image_width", side_range);
  m.image_height = b.u32(o + 12);
  if (m.image_height < 1 || m.image_height > kBlobMaxImageSide)
    bad(o + 12, "MODL.image_height", side_range);
  m.pixel_pitch_mm = b.positive(o + 16, "MODL.pixel_pitch_mm");

  const char* kind_name = model_kind_name(m.kind);
  auto require = [&](const char* tag, bool needed) {
    const bool present = found.count(tag) != 0;
    if (needed && !present)
      bad(modl.payload, "MODL.model_kind", std::string(kind_name) + " needs a " + tag + " section");
    if (!needed && present)
      bad(found.at(tag).header_offset, "tag", std::string(tag) + " is forbidden for " + kind_name);
  };
  require("KINE", needs_kine(m.kind));
  require("INTR", needs_kine(m.kind));
  require("PPOL", needs_ppol(m.kind));
  require("DOMN", true);
  require("VIEW", needs_view(m.kind));
  require("FLEX", needs_flex(m.kind));

  // DOMN first: INTR and VIEW are checked against it.
  const Section& domn = found.at("DOMN");
  if (domn.size < 72) expect_size(domn, "DOMN", 72);
  o = domn.payload;
  const std::uint32_t n_views = b.u32(o + 64);
  if (n_views < 1 || n_views > kMaxViews)
    bad(o + 64, "DOMN.n_views", "must be 1 .. 1024, is " + std::to_string(n_views));
  expect_size(domn, "DOMN", 72 + 24 * std::size_t{n_views});
  Domain& d = m.domain;
  d.alpha_min_deg = b.angle(o, "DOMN.alpha_min_deg");
  d.alpha_max_deg = b.angle(o + 8, "DOMN.alpha_max_deg");
  if (!(d.alpha_min_deg <= d.alpha_max_deg))
    bad(o, "DOMN.alpha_min_deg", "must be <= alpha_max_deg");
  d.beta_min_deg = b.angle(o + 16, "DOMN.beta_min_deg");
  d.beta_max_deg = b.angle(o + 24, "DOMN.beta_max_deg");
  if (!(d.beta_min_deg <= d.beta_max_deg))
    bad(o + 16, "DOMN.beta_min_deg", "must be <= beta_max_deg");
  d.sid_min_mm = b.positive(o + 32, "DOMN.sid_min_mm");
  d.sid_max_mm = b.f64(o + 40, "DOMN.sid_max_mm");
  if (!(d.sid_min_mm <= d.sid_max_mm)) bad(o + 32, "DOMN.sid_min_mm", "must be <= sid_max_mm");
  d.angle_tol_deg = b.f64(o + 48, "DOMN.angle_tol_deg");
  if (!(d.angle_tol_deg >= 0)) bad(o + 48, "DOMN.angle_tol_deg", "must be >= 0");
  d.sid_tol_mm = b.f64(o + 56, "DOMN.sid_tol_mm");
  if (!(d.sid_tol_mm >= 0)) bad(o + 56, "DOMN.sid_tol_mm", "must be >= 0");
  b.zero_u32(o + 68, "DOMN.reserved");
  for (std::uint32_t i = 0; i < n_views; ++i) {
    const std::size_t v = o + 72 + 24 * std::size_t{i};
    const std::string f = "DOMN.views[" + std::to_string(i) + "]";
    d.views.push_back({b.angle(v, f + ".alpha_deg"), b.angle(v + 8, f + ".beta_deg"),
                       b.positive(v + 16, f + ".sid_mm")});
  }

  if (needs_kine(m.kind)) {
    const Section& kine = found.at("KINE");
    expect_size(kine, "KINE", kKineSize);
    o = kine.payload;
    m.kin.E0_R = b.rotation(o, "KINE.E0_R");
    m.kin.E0_t = b.vec3(o + 72, "KINE.E0_t");
    m.kin.r = b.positive(o + 96, "KINE.r");
    m.kin.a = b.vec3(o + 104, "KINE.a");
    if (std::fabs(m.kin.a.norm() - 1.0) > kAxisTol)
      bad(o + 104, "KINE.a", "must be a unit vector, |a| = " + exact_text(m.kin.a.norm()));
    m.kin.p = b.vec3(o + 128, "KINE.p");
    m.kin.Eac = b.rotation(o + 152, "KINE.Eac_R");

    const Section& intr = found.at("INTR");
    expect_size(intr, "INTR", kIntrSize);
    o = intr.payload;
    const std::uint32_t fk = b.u32(o);
    b.zero_u32(o + 4, "INTR.reserved");
    if (!focal_kind_allowed(m.kind, fk))
      bad(o, "INTR.focal_kind", "is " + std::to_string(fk) + ", not allowed for " + kind_name);
    if (fk == 1) {
      m.focal_kind = FocalKind::Fixed;
      m.f_px = b.positive(o + 8, "INTR.f_px");
      m.sid_cal_mm = b.positive(o + 16, "INTR.sid_cal_mm");
    } else {
      m.focal_kind = FocalKind::LinearSid;
      m.k_px_per_mm = b.positive(o + 8, "INTR.k_px_per_mm");
      m.delta_mm = b.f64(o + 16, "INTR.delta_mm");
      if (!(d.sid_min_mm + m.delta_mm > 0))
        bad(o + 16, "INTR.delta_mm", "sid + delta must be > 0 over the SID range");
    }
  }

  if (needs_ppol(m.kind)) {
    const Section& ppol = found.at("PPOL");
    if (ppol.size < 8) expect_size(ppol, "PPOL", 40);
    o = ppol.payload;
    const std::uint32_t deg_u = b.u32(o), deg_v = b.u32(o + 4);
    if (deg_u > kMaxDegree) bad(o, "PPOL.deg_u", "must be 0 .. 6, is " + std::to_string(deg_u));
    if (deg_v > kMaxDegree) bad(o + 4, "PPOL.deg_v", "must be 0 .. 6, is " + std::to_string(deg_v));
    if (m.kind == ModelKind::Dumay && deg_u != 0) bad(o, "PPOL.deg_u", "DUMAY must have degree 0");
    if (m.kind == ModelKind::Dumay && deg_v != 0)
      bad(o + 4, "PPOL.deg_v", "DUMAY must have degree 0");
    const std::size_t n_u = (deg_u + 1) * (deg_u + 2) / 2, n_v = (deg_v + 1) * (deg_v + 2) / 2;
    expect_size(ppol, "PPOL", 40 + 8 * (n_u + n_v));
    AnglePoly p;
    p.alpha_c = b.f64(o + 8, "PPOL.alpha_c");
    p.alpha_s = b.positive(o + 16, "PPOL.alpha_s");
    p.beta_c = b.f64(o + 24, "PPOL.beta_c");
    p.beta_s = b.positive(o + 32, "PPOL.beta_s");
    m.u0_poly = m.v0_poly = p;
    m.u0_poly.degree = static_cast<int>(deg_u);
    m.v0_poly.degree = static_cast<int>(deg_v);
    m.u0_poly.coef.resize(n_u);
    m.v0_poly.coef.resize(n_v);
    for (std::size_t j = 0; j < n_u; ++j)
      m.u0_poly.coef[j] = b.f64(o + 40 + 8 * j, "PPOL.a_j[" + std::to_string(j) + "]");
    for (std::size_t j = 0; j < n_v; ++j)
      m.v0_poly.coef[j] = b.f64(o + 40 + 8 * (n_u + j), "PPOL.b_j[" + std::to_string(j) + "]");
  }

  if (needs_flex(m.kind)) {  // 1.1: the order of docs/blob-format.md 3.8
    const Section& flex = found.at("FLEX");
    if (flex.size < kFlexFixedSize) expect_size(flex, "FLEX", kFlexFixedSize);
    o = flex.payload;
    FlexTerms& f = m.flex;
    const std::uint32_t basis = b.u32(o), order = b.u32(o + 4);
    const int max_order = flex_max_order(basis);
    if (max_order < 0)
      bad(o, "FLEX.basis_kind", "must be 1 (POLY) or 2 (GRAVITY), is " + std::to_string(basis));
    if (order > static_cast<std::uint32_t>(max_order))
      bad(o + 4, "FLEX.order",
          "must be 0 .. " + std::to_string(max_order) + " for this basis, is " +
              std::to_string(order));
    f.basis.kind = static_cast<FlexBasisKind>(basis);
    f.basis.order = static_cast<int>(order);
    const std::uint32_t n_terms = static_cast<std::uint32_t>(f.basis.term_count());
    std::size_t total = 0;
    std::uint32_t n_coef[kFlexChannels];
    for (int ch = 0; ch < kFlexChannels; ++ch) {
      n_coef[ch] = b.u32(o + 88 + 4 * ch);
      if (n_coef[ch] > n_terms)
        bad(o + 88 + 4 * ch, std::string("FLEX.n_coef[") + flex_channel_name(ch) + "]",
            "is " + std::to_string(n_coef[ch]) + "; the basis has " + std::to_string(n_terms) +
                " terms");
      total += n_coef[ch];
    }
    b.zero_u32(o + 124, "FLEX.reserved");
    expect_size(flex, "FLEX", kFlexFixedSize + 8 * total);
    f.basis.alpha_c = b.f64(o + 8, "FLEX.alpha_c");
    f.basis.alpha_s = b.positive(o + 16, "FLEX.alpha_s");
    f.basis.beta_c = b.f64(o + 24, "FLEX.beta_c");
    f.basis.beta_s = b.positive(o + 32, "FLEX.beta_s");
    for (auto [off, field, out] :
         {std::tuple<std::size_t, const char*, Vec3*>{40, "FLEX.gravity_ref", &f.basis.gravity_ref},
          {64, "FLEX.gravity_axis", &f.basis.gravity_axis}}) {
      *out = b.vec3(o + off, field);
      if (std::fabs(out->norm() - 1.0) > kAxisTol)
        bad(o + off, field, "must be a unit vector, |g| = " + exact_text(out->norm()));
    }
    std::size_t c = o + kFlexFixedSize;
    for (int ch = 0; ch < kFlexChannels; ++ch) {
      const std::string field = std::string("FLEX.coef[") + flex_channel_name(ch) + "]";
      f.coef[ch].resize(n_coef[ch]);
      for (std::uint32_t j = 0; j < n_coef[ch]; ++j, c += 8)
        f.coef[ch][j] = b.f64(c, field + "[" + std::to_string(j) + "]");
    }
  }

  if (needs_view(m.kind)) {
    const Section& view = found.at("VIEW");
    if (view.size < 8) expect_size(view, "VIEW", 8);
    o = view.payload;
    const std::uint32_t rows = b.u32(o), cols = b.u32(o + 4);
    if (rows != n_views)
      bad(o, "VIEW.n_rows", "must equal DOMN n_views (" + std::to_string(n_views) + ")");
    const std::uint32_t want_cols = m.kind == ModelKind::M1 ? 2 : 15;
    if (cols != want_cols)
      bad(o + 4, "VIEW.n_cols", "must be " + std::to_string(want_cols) + " for " + kind_name);
    expect_size(view, "VIEW", 8 + 8 * std::size_t{rows} * cols);
    for (std::uint32_t i = 0; i < rows; ++i) {
      const std::size_t r = o + 8 + 8 * std::size_t{i} * cols;
      const std::string f = "VIEW.row[" + std::to_string(i) + "]";
      if (m.kind == ModelKind::M1) {
        m.view_pp.emplace_back(b.f64(r, f + ".u0"), b.f64(r + 8, f + ".v0"));
      } else {
        PerViewCamera c;
        c.f = b.positive(r, f + ".f");
        c.u0 = b.f64(r + 8, f + ".u0");
        c.v0 = b.f64(r + 16, f + ".v0");
        c.R = b.rotation(r + 24, f + ".R");
        c.t = b.vec3(r + 96, f + ".t");
        m.view_cams.push_back(c);
      }
    }
  }

  if (found.count("META")) {
    const Section& meta = found.at("META");
    if (meta.size < kMetaFixedSize) expect_size(meta, "META", kMetaFixedSize);
    o = meta.payload;
    Metadata& md = m.meta;
    md.created_unix_s = static_cast<std::int64_t>(b.u64(o));
    std::memcpy(md.dataset_sha256.data(), b.at(o + 8), 32);
    md.rms_px = b.f64(o + 40, "META.rms_px");
    md.mean_px = b.f64(o + 48, "META.mean_px");
    md.max_px = b.f64(o + 56, "META.max_px");
    md.n_points = b.u32(o + 64);
    md.n_rejected = b.u32(o + 68);
    md.seed = b.u32(o + 72);
    b.zero_u32(o + 76, "META.reserved");
    std::size_t s = o + kMetaFixedSize;
    const std::size_t meta_end = meta.payload + meta.size;
    for (auto [field, out] : {std::pair<const char*, std::string*>{"META.device", &md.device},
                              {"META.phantom", &md.phantom},
                              {"META.fitter_version", &md.fitter_version}}) {
      if (meta_end - s < 2) bad(s, field, "string length runs past the section");
      const std::uint16_t len = b.u16(s);
      if (len > kBlobMaxStringBytes)
        bad(s, field,
            "is " + std::to_string(len) + " bytes; at most " + std::to_string(kBlobMaxStringBytes));
      if (meta_end - s - 2 < len) bad(s, field, "string runs past the section");
      out->assign(reinterpret_cast<const char*>(b.at(s + 2)), len);
      if (!is_valid_utf8(*out)) bad(s + 2, field, "is not valid UTF-8 without NUL");
      s += 2 + std::size_t{len};
    }
    if (s != meta_end)
      bad(meta.header_offset + 8, "META.payload_size",
          "must equal 80 plus the three strings' 2 + length");
  }
  return m;
}

}  // namespace carm::fit
