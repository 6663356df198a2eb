// The writer: canonical_model() applies every rule of docs/blob-format.md section 4 (so a
// blob that the fitter writes is one every reader accepts), then encode_blob() lays out
// the bytes of sections 2 and 3.
#include <cmath>
#include <cstring>

#include "blob/blob_internal.hpp"
#include "geometry/geometry.hpp"  // nearest_rotation
#include "util/decimals.hpp"      // exact_text

namespace carm::fit {

using namespace blob_detail;

namespace {

[[noreturn]] void reject(const std::string& field, const std::string& why) {
  throw BlobError("cannot write the model blob: " + field + ": " + why, BlobError::kNoOffset,
                  field);
}


void check_finite(const std::string& field, double v) {
  if (!std::isfinite(v)) reject(field, "must be finite, is " + exact_text(v));
}
void check_angle(const std::string& field, double v) {
  check_finite(field, v);
  if (!(std::fabs(v) <= kMaxAngleDeg))
    reject(field, "must be within +-" + exact_text(kMaxAngleDeg) + " degrees, is " + exact_text(v) +
                      "; give degrees, unwrapped");
}
void check_positive(const std::string& field, double v) {
  check_finite(field, v);
  if (!(v > 0)) reject(field, "must be > 0, is " + exact_text(v));
}
template <typename M>
void check_finite_all(const std::string& field, const M& m) {
  for (Eigen::Index i = 0; i < m.size(); ++i)
    check_finite(field + "[" + std::to_string(i) + "]", m.data()[i]);
}

// Checked against the reader's tolerance, then projected onto SO(3) so that readers see
// about 1e-15. A matrix already that close is kept bit for bit, so re-encoding a decoded
// model gives the same bytes.
Mat3 canonical_rotation(const std::string& field, const Mat3& R) {
  check_finite_all(field, R);
  const double err = orthonormality_error(R);
  if (err > kRotationTol || !(R.determinant() > 0))
    reject(field, "is not a rotation (max |R^T R - I| = " + exact_text(err) + ", det = " +
                      exact_text(R.determinant()) + "); it must be orthonormal with det +1");
  // An SVD projection leaves a few 1e-16: anything that close is kept as it is, so that
  // canonicalising a canonical model (a decoded blob) changes no bit.
  if (err <= 1e-14) return R;
  return nearest_rotation(R);  // det > 0 here, so its reflection fix never applies
}

Vec3 canonical_axis(const std::string& field, const Vec3& a) {
  check_finite_all(field, a);
  const double n = a.norm();
  if (std::fabs(n - 1.0) > kAxisTol) reject(field, "must be a unit vector, |a| = " + exact_text(n));
  if (std::fabs(n - 1.0) <= 1e-15) return a;
  const Vec3 u = a / n;
  if (std::fabs(u.norm() - 1.0) > 1e-12) reject(field, "cannot be normalised");
  return u;
}

void check_string(const std::string& field, const std::string& s) {
  if (s.size() > kBlobMaxStringBytes)
    reject(field, "is " + std::to_string(s.size()) + " bytes; at most " +
                      std::to_string(kBlobMaxStringBytes));
  if (!is_valid_utf8(s)) reject(field, "is not valid UTF-8 (or holds a NUL byte)");
}

AnglePoly canonical_poly(const std::string& field, const AnglePoly& p) {
  if (p.degree < 0 || p.degree > static_cast<int>(kMaxDegree))
    reject(field + ".degree", "must be 0 .. 6, is " + std::to_string(p.degree));
  const std::size_t n = static_cast<std::size_t>(AnglePoly::term_count(p.degree));
  if (p.coef.size() != n)
    reject(field + ".coef", "has " + std::to_string(p.coef.size()) + " terms; degree " +
                                std::to_string(p.degree) + " needs " + std::to_string(n));
  for (std::size_t j = 0; j < n; ++j)
    check_finite(field + ".coef[" + std::to_string(j) + "]", p.coef[j]);
  check_finite(field + ".alpha_c", p.alpha_c);
  check_positive(field + ".alpha_s", p.alpha_s);
  check_finite(field + ".beta_c", p.beta_c);
  check_positive(field + ".beta_s", p.beta_s);
  return p;
}

// FLEX (1.1): a known basis within its order limit, each channel at most the basis's terms,
// everything finite, the normalisation positive, both gravity vectors unit (stored for
// either basis kind, so that one layout serves both).
FlexTerms canonical_flex(const FlexTerms& f) {
  FlexTerms c;
  const std::uint32_t kind = static_cast<std::uint32_t>(f.basis.kind);
  const int max_order = flex_max_order(kind);
  if (max_order < 0)
    reject("FLEX.basis_kind", "must be 1 (POLY) or 2 (GRAVITY), is " + std::to_string(kind));
  if (f.basis.order < 0 || f.basis.order > max_order)
    reject("FLEX.order", "must be 0 .. " + std::to_string(max_order) + " for this basis, is " +
                             std::to_string(f.basis.order));
  c.basis = f.basis;
  check_finite("FLEX.alpha_c", f.basis.alpha_c);
  check_positive("FLEX.alpha_s", f.basis.alpha_s);
  check_finite("FLEX.beta_c", f.basis.beta_c);
  check_positive("FLEX.beta_s", f.basis.beta_s);
  c.basis.gravity_ref = canonical_axis("FLEX.gravity_ref", f.basis.gravity_ref);
  c.basis.gravity_axis = canonical_axis("FLEX.gravity_axis", f.basis.gravity_axis);
  const std::size_t n_terms = static_cast<std::size_t>(f.basis.term_count());
  for (int ch = 0; ch < kFlexChannels; ++ch) {
    const std::string field = std::string("FLEX.coef[") + flex_channel_name(ch) + "]";
    if (f.coef[ch].size() > n_terms)
      reject(field, "has " + std::to_string(f.coef[ch].size()) + " terms; the basis has " +
                        std::to_string(n_terms));
    for (std::size_t j = 0; j < f.coef[ch].size(); ++j)
      check_finite(field + "[" + std::to_string(j) + "]", f.coef[ch][j]);
    c.coef[ch] = f.coef[ch];
  }
  return c;
}

class ByteWriter {
 public:
  void u16(std::uint16_t v) {
    for (int i = 0; i < 2; ++i) b_.push_back(static_cast<std::uint8_t>(v >> (8 * i)));
  }
  void u32(std::uint32_t v) {
    for (int i = 0; i < 4; ++i) b_.push_back(static_cast<std::uint8_t>(v >> (8 * i)));
  }
  void u64(std::uint64_t v) {
    for (int i = 0; i < 8; ++i) b_.push_back(static_cast<std::uint8_t>(v >> (8 * i)));
  }
  void i64(std::int64_t v) { u64(static_cast<std::uint64_t>(v)); }
  void f64(double v) {
    std::uint64_t bits;
    std::memcpy(&bits, &v, sizeof bits);
    u64(bits);
  }
  void mat3(const Mat3& m) {  // row-major
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) f64(m(r, c));
  }
  void vec3(const Vec3& v) {
    for (int i = 0; i < 3; ++i) f64(v[i]);
  }
  void bytes(const void* p, std::size_t n) {
    const auto* q = static_cast<const std::uint8_t*>(p);
    b_.insert(b_.end(), q, q + n);
  }
  void str(const std::string& s) {
    u16(static_cast<std::uint16_t>(s.size()));
    bytes(s.data(), s.size());
  }
  std::vector<std::uint8_t>& data() { return b_; }

 private:
  std::vector<std::uint8_t> b_;
};

void put_section(ByteWriter& out, const char tag[5], bool critical, ByteWriter& payload) {
  out.bytes(tag, 4);
  out.u32(critical ? kCriticalBit : 0u);
  out.u32(static_cast<std::uint32_t>(payload.data().size()));
  out.u32(0);
  out.bytes(payload.data().data(), payload.data().size());
}

}  // namespace

Model canonical_model(const Model& m) {
  Model c;  // fields the kind does not store stay at their defaults, as a reader sets them
  if (!valid_kind(static_cast<std::uint32_t>(m.kind)))
    reject("MODL.model_kind",
           "must be 1 .. 6, is " + std::to_string(static_cast<std::uint32_t>(m.kind)));
  c.kind = m.kind;
  if (m.flags & ~(kModelDewarped | kModelMirroredU | kModelMirroredV))
    reject("MODL.flags",
           "only bits 0 (dewarped), 1 and 2 (read-out mirrored in u, v) are defined; "
           "reserved bits are set");
  if ((m.flags & kModelMirroredU) && (m.flags & kModelMirroredV))
    reject("MODL.flags",
           "the read-out is mirrored in u and in v: that is a half turn, write it as proper");
  c.flags = m.flags;
  const std::string side_range = "must be 1 .. " + std::to_string(kBlobMaxImageSide);
  if (m.image_width < 1 || m.image_width > kBlobMaxImageSide)
    reject("MODL.image_width", side_range + ", is " + std::to_string(m.image_width));
  if (m.image_height < 1 || m.image_height > kBlobMaxImageSide)
    reject("MODL.image_height", side_range + ", is " + std::to_string(m.image_height));
  c.image_width = m.image_width;
  c.image_height = m.image_height;
  check_positive("MODL.pixel_pitch_mm", m.pixel_pitch_mm);
  c.pixel_pitch_mm = m.pixel_pitch_mm;

  // DOMN first: INTR and VIEW are checked against it.
  const Domain& d = m.domain;
  check_angle("DOMN.alpha_min_deg", d.alpha_min_deg);
  check_angle("DOMN.alpha_max_deg", d.alpha_max_deg);
  if (!(d.alpha_min_deg <= d.alpha_max_deg))
    reject("DOMN.alpha_min_deg", "must be <= alpha_max_deg");
  check_angle("DOMN.beta_min_deg", d.beta_min_deg);
  check_angle("DOMN.beta_max_deg", d.beta_max_deg);
  if (!(d.beta_min_deg <= d.beta_max_deg)) reject("DOMN.beta_min_deg", "must be <= beta_max_deg");
  check_positive("DOMN.sid_min_mm", d.sid_min_mm);
  check_finite("DOMN.sid_max_mm", d.sid_max_mm);
  if (!(d.sid_min_mm <= d.sid_max_mm)) reject("DOMN.sid_min_mm", "must be <= sid_max_mm");
  check_finite("DOMN.angle_tol_deg", d.angle_tol_deg);
  if (!(d.angle_tol_deg >= 0)) reject("DOMN.angle_tol_deg", "must be >= 0");
  check_finite("DOMN.sid_tol_mm", d.sid_tol_mm);
  if (!(d.sid_tol_mm >= 0)) reject("DOMN.sid_tol_mm", "must be >= 0");
  if (d.views.empty() || d.views.size() > kMaxViews)
    reject("DOMN.n_views", "must be 1 .. 1024, is " + std::to_string(d.views.size()));
  // What the default runtime can hold (include/carm/carm.h CARM_MAX_*): never write a blob
  // that carm_load refuses with CARM_ERR_LIMIT.
  const std::size_t kind_limit = m.kind == ModelKind::M1        ? kBlobMaxM1Views
                                 : m.kind == ModelKind::PerView ? kBlobMaxPerViewViews
                                                                : kBlobMaxViews;
  if (d.views.size() > kind_limit)
    reject("DOMN.n_views", std::string("a ") + model_kind_name(m.kind) + " model of " +
                               std::to_string(d.views.size()) +
                               " views exceeds the runtime's limit of " +
                               std::to_string(kind_limit) +
                               " views for that kind; fit fewer views or use m2 / m3");
  for (std::size_t i = 0; i < d.views.size(); ++i) {
    const std::string f = "DOMN.views[" + std::to_string(i) + "]";
    check_angle(f + ".alpha_deg", d.views[i].alpha_deg);
    check_angle(f + ".beta_deg", d.views[i].beta_deg);
    check_positive(f + ".sid_mm", d.views[i].sid_mm);
  }
  c.domain = d;

  if (needs_kine(m.kind)) {
    c.kin.E0_R = canonical_rotation("KINE.E0_R", m.kin.E0_R);
    check_finite_all("KINE.E0_t", m.kin.E0_t);
    c.kin.E0_t = m.kin.E0_t;
    check_positive("KINE.r", m.kin.r);
    c.kin.r = m.kin.r;
    c.kin.a = canonical_axis("KINE.a", m.kin.a);
    check_finite_all("KINE.p", m.kin.p);
    c.kin.p = m.kin.p;
    c.kin.Eac = canonical_rotation("KINE.Eac_R", m.kin.Eac);

    c.focal_kind = m.focal_kind;
    if (!focal_kind_allowed(m.kind, static_cast<std::uint32_t>(m.focal_kind)))
      reject("INTR.focal_kind", std::string("model kind ") + model_kind_name(m.kind) +
                                    " cannot use focal kind " +
                                    std::to_string(static_cast<std::uint32_t>(m.focal_kind)) +
                                    " (M1, M2: FIXED; M3: LINEAR_SID; DUMAY, FLEX: either)");
    if (m.focal_kind == FocalKind::Fixed) {
      check_positive("INTR.f_px", m.f_px);
      check_positive("INTR.sid_cal_mm", m.sid_cal_mm);
      c.f_px = m.f_px;
      c.sid_cal_mm = m.sid_cal_mm;
    } else {
      check_positive("INTR.k_px_per_mm", m.k_px_per_mm);
      check_finite("INTR.delta_mm", m.delta_mm);
      if (!(d.sid_min_mm + m.delta_mm > 0))
        reject("INTR.delta_mm",
               "sid + delta must be > 0 over the SID range; sid_min_mm + delta = " +
                   exact_text(d.sid_min_mm + m.delta_mm));
      c.k_px_per_mm = m.k_px_per_mm;
      c.delta_mm = m.delta_mm;
    }
  }

  if (needs_ppol(m.kind)) {
    c.u0_poly = canonical_poly("PPOL.u0_poly", m.u0_poly);
    c.v0_poly = canonical_poly("PPOL.v0_poly", m.v0_poly);
    // One normalisation for both polynomials in 1.0.
    if (m.u0_poly.alpha_c != m.v0_poly.alpha_c || m.u0_poly.alpha_s != m.v0_poly.alpha_s ||
        m.u0_poly.beta_c != m.v0_poly.beta_c || m.u0_poly.beta_s != m.v0_poly.beta_s)
      reject("PPOL.alpha_c", "u0 and v0 polynomials must share alpha_c, alpha_s, beta_c, beta_s");
    if (m.kind == ModelKind::Dumay && (m.u0_poly.degree != 0 || m.v0_poly.degree != 0))
      reject("PPOL.deg_u", "DUMAY must have degree 0 principal-point polynomials");
  }

  if (needs_flex(m.kind)) c.flex = canonical_flex(m.flex);

  if (m.kind == ModelKind::M1) {
    if (m.view_pp.size() != d.views.size())
      reject("VIEW.n_rows",
             "M1 needs one (u0, v0) per calibrated view: " + std::to_string(m.view_pp.size()) +
                 " rows for " + std::to_string(d.views.size()) + " views");
    for (std::size_t i = 0; i < m.view_pp.size(); ++i)
      check_finite_all("VIEW.row[" + std::to_string(i) + "]", m.view_pp[i]);
    c.view_pp = m.view_pp;
  } else if (m.kind == ModelKind::PerView) {
    if (m.view_cams.size() != d.views.size())
      reject("VIEW.n_rows", "PER_VIEW needs one camera per calibrated view: " +
                                std::to_string(m.view_cams.size()) + " rows for " +
                                std::to_string(d.views.size()) + " views");
    for (std::size_t i = 0; i < m.view_cams.size(); ++i) {
      const std::string f = "VIEW.row[" + std::to_string(i) + "]";
      const PerViewCamera& v = m.view_cams[i];
      PerViewCamera out;
      check_positive(f + ".f", v.f);
      check_finite(f + ".u0", v.u0);
      check_finite(f + ".v0", v.v0);
      out.f = v.f;
      out.u0 = v.u0;
      out.v0 = v.v0;
      out.R = canonical_rotation(f + ".R", v.R);
      check_finite_all(f + ".t", v.t);
      out.t = v.t;
      c.view_cams.push_back(out);
    }
  }

  const Metadata& md = m.meta;
  check_finite("META.rms_px", md.rms_px);
  check_finite("META.mean_px", md.mean_px);
  check_finite("META.max_px", md.max_px);
  check_string("META.device", md.device);
  check_string("META.phantom", md.phantom);
  check_string("META.fitter_version", md.fitter_version);
  c.meta = md;
  return c;
}

std::vector<std::uint8_t> encode_blob(const Model& model) {
  const Model m = canonical_model(model);
  std::uint32_t count = 0;
  ByteWriter body;

  ByteWriter modl;
  modl.u32(static_cast<std::uint32_t>(m.kind));
  modl.u32(m.flags);
  modl.u32(m.image_width);
  modl.u32(m.image_height);
  modl.f64(m.pixel_pitch_mm);
  put_section(body, "MODL", true, modl);
  ++count;

  if (needs_kine(m.kind)) {
    ByteWriter kine;
    kine.mat3(m.kin.E0_R);
    kine.vec3(m.kin.E0_t);
    kine.f64(m.kin.r);
    kine.vec3(m.kin.a);
    kine.vec3(m.kin.p);
    kine.mat3(m.kin.Eac);
    put_section(body, "KINE", true, kine);
    ByteWriter intr;
    intr.u32(static_cast<std::uint32_t>(m.focal_kind));
    intr.u32(0);
    if (m.focal_kind == FocalKind::Fixed) {
      intr.f64(m.f_px);
      intr.f64(m.sid_cal_mm);
    } else {
      intr.f64(m.k_px_per_mm);
      intr.f64(m.delta_mm);
    }
    put_section(body, "INTR", true, intr);
    count += 2;
  }

  if (needs_ppol(m.kind)) {
    ByteWriter ppol;
    ppol.u32(static_cast<std::uint32_t>(m.u0_poly.degree));
    ppol.u32(static_cast<std::uint32_t>(m.v0_poly.degree));
    ppol.f64(m.u0_poly.alpha_c);
    ppol.f64(m.u0_poly.alpha_s);
    ppol.f64(m.u0_poly.beta_c);
    ppol.f64(m.u0_poly.beta_s);
    for (double c : m.u0_poly.coef) ppol.f64(c);
    for (double c : m.v0_poly.coef) ppol.f64(c);
    put_section(body, "PPOL", true, ppol);
    ++count;
  }

  ByteWriter domn;
  const Domain& d = m.domain;
  for (double v : {d.alpha_min_deg, d.alpha_max_deg, d.beta_min_deg, d.beta_max_deg, d.sid_min_mm,
                   d.sid_max_mm, d.angle_tol_deg, d.sid_tol_mm})
    domn.f64(v);
  domn.u32(static_cast<std::uint32_t>(d.views.size()));
  domn.u32(0);
  for (const ViewKey& v : d.views) {
    domn.f64(v.alpha_deg);
    domn.f64(v.beta_deg);
    domn.f64(v.sid_mm);
  }
  put_section(body, "DOMN", true, domn);
  ++count;

  if (needs_flex(m.kind)) {
    const FlexTerms& f = m.flex;
    ByteWriter flex;
    flex.u32(static_cast<std::uint32_t>(f.basis.kind));
    flex.u32(static_cast<std::uint32_t>(f.basis.order));
    for (double v : {f.basis.alpha_c, f.basis.alpha_s, f.basis.beta_c, f.basis.beta_s}) flex.f64(v);
    flex.vec3(f.basis.gravity_ref);
    flex.vec3(f.basis.gravity_axis);
    for (const std::vector<double>& ch : f.coef) flex.u32(static_cast<std::uint32_t>(ch.size()));
    flex.u32(0);
    for (const std::vector<double>& ch : f.coef)
      for (double v : ch) flex.f64(v);
    put_section(body, "FLEX", true, flex);
    ++count;
  }

  if (needs_view(m.kind)) {
    ByteWriter view;
    view.u32(static_cast<std::uint32_t>(d.views.size()));
    if (m.kind == ModelKind::M1) {
      view.u32(2);
      for (const Eigen::Vector2d& pp : m.view_pp) {
        view.f64(pp.x());
        view.f64(pp.y());
      }
    } else {
      view.u32(15);
      for (const PerViewCamera& c : m.view_cams) {
        view.f64(c.f);
        view.f64(c.u0);
        view.f64(c.v0);
        view.mat3(c.R);
        view.vec3(c.t);
      }
    }
    put_section(body, "VIEW", true, view);
    ++count;
  }

  ByteWriter meta;
  const Metadata& md = m.meta;
  meta.i64(md.created_unix_s);
  meta.bytes(md.dataset_sha256.data(), md.dataset_sha256.size());
  meta.f64(md.rms_px);
  meta.f64(md.mean_px);
  meta.f64(md.max_px);
  meta.u32(md.n_points);
  meta.u32(md.n_rejected);
  meta.u32(md.seed);
  meta.u32(0);
  meta.str(md.device);
  meta.str(md.phantom);
  meta.str(md.fitter_version);
  put_section(body, "META", false, meta);
  ++count;

  ByteWriter out;
  out.bytes(kMagic, sizeof kMagic);
  out.u16(kBlobVersionMajor);
  out.u16(blob_version_minor(m));
  out.u32(static_cast<std::uint32_t>(kHeaderSize + body.data().size() + kCrcSize));
  out.u32(count);
  out.u32(0);
  out.bytes(body.data().data(), body.data().size());
  out.u32(crc32(out.data().data(), out.data().size()));
  return std::move(out.data());
}

}  // namespace carm::fit
