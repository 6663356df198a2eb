// The blob writer and reader against docs/blob-format.md: round trips, the CRC check value,
// writer rejections naming the field, reader rejections at the spec's byte offsets, the
// corruption sweeps, and the JSON twin.
#include "blob/blob.hpp"

#include <cjson/cJSON.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <functional>
#include <limits>
#include <memory>
#include <string>

#include "expect_write_rejected.hpp"
#include "util/file_io.hpp"

using namespace carm::fit;

namespace {

const char* const kGoldenNames[] = {"m1_12views", "m2_deg2", "m3_deg4", "dumay", "per_view"};

std::vector<std::uint8_t> golden_blob(const std::string& name) {
  return read_file_bytes(std::string(CARM_GOLDEN_DIR) + "/" + name + ".carm");
}

Mat3 rot(double x, double y, double z, double deg) {
  return Eigen::AngleAxisd(deg * M_PI / 180.0, Vec3(x, y, z).normalized()).toRotationMatrix();
}

// A valid model of each kind, with rotations a little off SO(3) as an optimiser leaves them.
Model make_model(ModelKind kind) {
  Model m;
  m.kind = kind;
  m.image_width = 1240;
  m.image_height = 960;
  m.pixel_pitch_mm = 0.308;
  m.kin.E0_R = rot(0.2, -0.7, 0.4, 33.0);
  m.kin.E0_R(0, 1) += 3e-11;  // not orthonormal to 1e-15: the writer must project it
  m.kin.E0_t = Vec3(10.5, -20.25, -760.0);
  m.kin.r = 777.7;
  m.kin.a = Vec3(0.03, 0.999, -0.02).normalized() * (1 + 4e-11);
  m.kin.p = Vec3(3.5, 0, 790.0);
  m.kin.Eac = rot(0.1, 0.2, 1.0, 90.3);
  m.domain = Domain{
      -40, 50, -30, 30, 900, 1200, 0.5, 1.0, {{0, 0, 1000}, {30, 10, 1000}, {-40, -30, 1100}}};
  if (kind == ModelKind::M3) {
    m.focal_kind = FocalKind::LinearSid;
    m.k_px_per_mm = 3.3;
    m.delta_mm = 8.5;
  } else {
    m.focal_kind = FocalKind::Fixed;
    m.f_px = 3250.5;
    m.sid_cal_mm = 1000;
  }
  if (kind == ModelKind::M2 || kind == ModelKind::M3 || kind == ModelKind::Dumay) {
    const int deg = kind == ModelKind::M3 ? 4 : kind == ModelKind::M2 ? 2 : 0;
    for (AnglePoly* p : {&m.u0_poly, &m.v0_poly}) {
      p->degree = deg;
      p->alpha_c = 5;
      p->alpha_s = 45;
      p->beta_c = 0;
      p->beta_s = 30;
      p->coef.assign(AnglePoly::term_count(deg), 0.0);
      for (std::size_t j = 0; j < p->coef.size(); ++j)
        p->coef[j] = (p == &m.u0_poly ? 619.5 : 479.5) / (1 + 7 * j);
    }
  }
  if (kind == ModelKind::M1)
    m.view_pp = {Eigen::Vector2d(619.0, 480.5), Eigen::Vector2d(621.25, 478.0),
                 Eigen::Vector2d(617.5, 482.0)};
  if (kind == ModelKind::PerView) {
    for (int i = 0; i < 3; ++i) {
      PerViewCamera c;
      c.f = 3200 + 10 * i;
      c.u0 = 620 - i;
      c.v0 = 480 + i;
      c.R = rot(1, i, 2, 10.0 * i + 5);
      c.t = Vec3(i, -i, 780 + i);
      m.view_cams.push_back(c);
    }
  }
  m.meta.created_unix_s = -12345;  // i64 two's complement, negative on purpose
  m.meta.dataset_sha256[0] = 0xab;
  m.meta.dataset_sha256[31] = 0x01;
  m.meta.rms_px = 0.4;
  m.meta.n_points = 7;
  m.meta.seed = 42;
  m.meta.device = "Artis zee";
  m.meta.phantom = "board";
  m.meta.fitter_version = "carm 0.1.0";
  return m;
}

const ModelKind kAllKinds[] = {ModelKind::M1, ModelKind::M2, ModelKind::M3, ModelKind::Dumay,
                               ModelKind::PerView};

bool same_bits(double a, double b) {
  return std::memcmp(&a, &b, sizeof a) == 0;
}

template <typename M>
void expect_same_bits(const M& a, const M& b, const std::string& what) {
  ASSERT_EQ(a.size(), b.size()) << what;
  for (Eigen::Index i = 0; i < a.size(); ++i)
    EXPECT_TRUE(same_bits(a.data()[i], b.data()[i]))
        << what << "[" << i << "]: " << a.data()[i] << " vs " << b.data()[i];
}

void expect_same_model(const Model& a, const Model& b) {
  EXPECT_EQ(a.kind, b.kind);
  EXPECT_EQ(a.flags, b.flags);
  EXPECT_EQ(a.image_width, b.image_width);
  EXPECT_EQ(a.image_height, b.image_height);
  EXPECT_TRUE(same_bits(a.pixel_pitch_mm, b.pixel_pitch_mm));
  expect_same_bits(a.kin.E0_R, b.kin.E0_R, "E0_R");
  expect_same_bits(a.kin.E0_t, b.kin.E0_t, "E0_t");
  EXPECT_TRUE(same_bits(a.kin.r, b.kin.r));
  expect_same_bits(a.kin.a, b.kin.a, "a");
  expect_same_bits(a.kin.p, b.kin.p, "p");
  expect_same_bits(a.kin.Eac, b.kin.Eac, "Eac");
  EXPECT_EQ(a.focal_kind, b.focal_kind);
  for (auto [x, y] : {std::pair{a.f_px, b.f_px},
                      {a.sid_cal_mm, b.sid_cal_mm},
                      {a.k_px_per_mm, b.k_px_per_mm},
                      {a.delta_mm, b.delta_mm}})
    EXPECT_TRUE(same_bits(x, y));
  for (auto [p, q] : {std::pair{&a.u0_poly, &b.u0_poly}, {&a.v0_poly, &b.v0_poly}}) {
    EXPECT_EQ(p->degree, q->degree);
    for (auto [x, y] : {std::pair{p->alpha_c, q->alpha_c},
                        {p->alpha_s, q->alpha_s},
                        {p->beta_c, q->beta_c},
                        {p->beta_s, q->beta_s}})
      EXPECT_TRUE(same_bits(x, y));
    ASSERT_EQ(p->coef.size(), q->coef.size());
    for (std::size_t j = 0; j < p->coef.size(); ++j) EXPECT_TRUE(same_bits(p->coef[j], q->coef[j]));
  }
  const Domain &d = a.domain, &e = b.domain;
  for (auto [x, y] : {std::pair{d.alpha_min_deg, e.alpha_min_deg},
                      {d.alpha_max_deg, e.alpha_max_deg},
                      {d.beta_min_deg, e.beta_min_deg},
                      {d.beta_max_deg, e.beta_max_deg},
                      {d.sid_min_mm, e.sid_min_mm},
                      {d.sid_max_mm, e.sid_max_mm},
                      {d.angle_tol_deg, e.angle_tol_deg},
                      {d.sid_tol_mm, e.sid_tol_mm}})
    EXPECT_TRUE(same_bits(x, y));
  ASSERT_EQ(d.views.size(), e.views.size());
  for (std::size_t i = 0; i < d.views.size(); ++i) {
    EXPECT_TRUE(same_bits(d.views[i].alpha_deg, e.views[i].alpha_deg));
    EXPECT_TRUE(same_bits(d.views[i].beta_deg, e.views[i].beta_deg));
    EXPECT_TRUE(same_bits(d.views[i].sid_mm, e.views[i].sid_mm));
  }
  ASSERT_EQ(a.view_pp.size(), b.view_pp.size());
  for (std::size_t i = 0; i < a.view_pp.size(); ++i)
    expect_same_bits(a.view_pp[i], b.view_pp[i], "view_pp");
  ASSERT_EQ(a.view_cams.size(), b.view_cams.size());
  for (std::size_t i = 0; i < a.view_cams.size(); ++i) {
    const PerViewCamera &c = a.view_cams[i], &k = b.view_cams[i];
    EXPECT_TRUE(same_bits(c.f, k.f) && same_bits(c.u0, k.u0) && same_bits(c.v0, k.v0));
    expect_same_bits(c.R, k.R, "view R");
    expect_same_bits(c.t, k.t, "view t");
  }
  EXPECT_EQ(a.meta.created_unix_s, b.meta.created_unix_s);
  EXPECT_EQ(a.meta.dataset_sha256, b.meta.dataset_sha256);
  EXPECT_TRUE(same_bits(a.meta.rms_px, b.meta.rms_px) &&
              same_bits(a.meta.mean_px, b.meta.mean_px) && same_bits(a.meta.max_px, b.meta.max_px));
  EXPECT_EQ(a.meta.n_points, b.meta.n_points);
  EXPECT_EQ(a.meta.n_rejected, b.meta.n_rejected);
  EXPECT_EQ(a.meta.seed, b.meta.seed);
  EXPECT_EQ(a.meta.device, b.meta.device);
  EXPECT_EQ(a.meta.phantom, b.meta.phantom);
  EXPECT_EQ(a.meta.fitter_version, b.meta.fitter_version);
}

// --- Raw byte editing, from the layout of the spec (not from the writer's code). -------
std::uint32_t get_u32(const std::vector<std::uint8_t>& b, std::size_t o) {
  return b[o] | (b[o + 1] << 8) | (b[o + 2] << 16) | (std::uint32_t{b[o + 3]} << 24);
}
void set_u32(std::vector<std::uint8_t>& b, std::size_t o, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) b[o + i] = static_cast<std::uint8_t>(v >> (8 * i));
}
void set_u16(std::vector<std::uint8_t>& b, std::size_t o, std::uint16_t v) {
  b[o] = v & 0xff;
  b[o + 1] = v >> 8;
}
void set_f64(std::vector<std::uint8_t>& b, std::size_t o, double v) {
  std::uint64_t bits;
  std::memcpy(&bits, &v, 8);
  for (int i = 0; i < 8; ++i) b[o + i] = static_cast<std::uint8_t>(bits >> (8 * i));
}
void fix_crc(std::vector<std::uint8_t>& b) {
  set_u32(b, 12, static_cast<std::uint32_t>(b.size()));
  set_u32(b, b.size() - 4, crc32(b.data(), b.size() - 4));
}
// Offset of the section header with this tag; the payload starts 16 bytes later.
std::size_t section_at(const std::vector<std::uint8_t>& b, const char* tag) {
  std::size_t pos = 24;
  for (std::uint32_t i = 0; i < get_u32(b, 16); ++i) {
    if (std::memcmp(&b[pos], tag, 4) == 0) return pos;
    pos += 16 + get_u32(b, pos + 8);
  }
  ADD_FAILURE() << "no section " << tag;
  return 0;
}
// Inserts a section right before the CRC.
void append_section(std::vector<std::uint8_t>& b, const char* tag, std::uint32_t flags,
                    const std::vector<std::uint8_t>& payload) {
  std::vector<std::uint8_t> s(16);
  std::memcpy(s.data(), tag, 4);
  set_u32(s, 4, flags);
  set_u32(s, 8, static_cast<std::uint32_t>(payload.size()));
  s.insert(s.end(), payload.begin(), payload.end());
  b.insert(b.end() - 4, s.begin(), s.end());
  set_u32(b, 16, get_u32(b, 16) + 1);
  fix_crc(b);
}

// Decoding must fail at `offset` with a message naming `field`.
void expect_rejected(const std::vector<std::uint8_t>& b, std::size_t offset,
                     const std::string& field) {
  try {
    decode_blob(b);
    ADD_FAILURE() << "accepted a blob that is bad at byte " << offset << " (" << field << ")";
  } catch (const BlobError& e) {
    EXPECT_EQ(e.offset(), offset) << e.what();
    EXPECT_NE(std::string(e.what()).find(field), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("byte " + std::to_string(offset)), std::string::npos)
        << e.what();
  }
}

}  // namespace

TEST(Crc32, CheckValueOfTheSpec) {
  const char* s = "123456789";
  EXPECT_EQ(crc32(reinterpret_cast<const std::uint8_t*>(s), 9), 0xCBF43926u);
  EXPECT_EQ(crc32(nullptr, 0), 0u);
}

// The read-out flags (1.2): kept by a round trip, version_minor 2 only when one is set
// (bytes 10..11 of the header), and the same model with the bit clear keeps the minor of
// its kind (1.0 / 1.1 bytes unchanged).
TEST(RoundTrip, ReadoutFlagsAndTheirMinorVersion) {
  for (ModelKind kind : {ModelKind::M1, ModelKind::M2, ModelKind::M3, ModelKind::PerView}) {
    Model m = make_model(kind);
    const std::vector<std::uint8_t> plain = encode_blob(m);
    EXPECT_EQ(plain[10], 0) << model_kind_name(kind);
    for (std::uint32_t bits : {kModelMirroredU, kModelMirroredV, kModelMirroredU | kModelDewarped}) {
      m.flags = bits;
      const std::vector<std::uint8_t> b = encode_blob(m);
      EXPECT_EQ(b[10], 2) << model_kind_name(kind);
      EXPECT_EQ(b[11], 0);
      EXPECT_EQ(decode_blob(b).flags, bits);
      EXPECT_EQ(readout_of_flags(bits),
                bits & kModelMirroredU ? Readout::MirroredU : Readout::MirroredV);
    }
  }
}

TEST(RoundTrip, EveryKindIsBitExactAfterCanonicalisation) {
  for (ModelKind kind : kAllKinds) {
    SCOPED_TRACE(model_kind_name(kind));
    const Model m = make_model(kind);
    const std::vector<std::uint8_t> blob = encode_blob(m);
    const Model back = decode_blob(blob);
    expect_same_model(back, canonical_model(m));
    // Re-encoding what a reader saw gives the same bytes: canonicalisation is idempotent.
    EXPECT_EQ(encode_blob(back), blob);
    // Only the tiny defects were repaired.
    if (kind != ModelKind::PerView) {
      EXPECT_LT(
          (back.kin.E0_R.transpose() * back.kin.E0_R - Mat3::Identity()).cwiseAbs().maxCoeff(),
          2e-15);
      EXPECT_LT(std::fabs(back.kin.a.norm() - 1.0), 2e-15);
      EXPECT_LT((back.kin.E0_R - m.kin.E0_R).cwiseAbs().maxCoeff(), 1e-10);
      EXPECT_LT((back.kin.a - m.kin.a).cwiseAbs().maxCoeff(), 1e-10);
    }
    // Evaluations agree with those of the original model to rounding.
    Pose p0, p1;
    ASSERT_EQ(reference_eval(m, 12.5, -7.25, 1000.0, &p0), EvalStatus::Ok);
    ASSERT_EQ(reference_eval(back, 12.5, -7.25, 1000.0, &p1), EvalStatus::Ok);
    EXPECT_LT((p0.P - p1.P).cwiseAbs().maxCoeff() / p0.P.cwiseAbs().maxCoeff(), 1e-9);
  }
}

// Idempotence over many rotations as a fit leaves them (off SO(3) by 1e-16 .. 1e-10):
// a blob decoded and written again gives the same bytes. carm-fit's per-view blobs once
// did not: an SVD projection can leave R a few 1e-16 short of orthonormal, and a second
// canonicalisation projected it again, moving its last bits.
TEST(RoundTrip, ReencodingIsIdempotentForManyRotations) {
  std::uint64_t state = 12345;
  auto uniform = [&state]() {  // a small LCG: the same rotations on every platform
    state = state * 6364136223846793005ull + 1442695040888963407ull;
    return double(state >> 11) / double(1ull << 53);
  };
  // 1000 rotations, in blobs of 125 views (the runtime's PER_VIEW limit is 128)
  for (int chunk = 0; chunk < 8; ++chunk) {
    Model m = make_model(ModelKind::PerView);
    m.domain.views.clear();
    m.view_cams.clear();
    for (int i = 0; i < 125; ++i) {
      PerViewCamera c;
      c.f = 3200;
      c.u0 = 620;
      c.v0 = 480;
      c.R = rot(uniform() - 0.5, uniform() - 0.5, uniform() - 0.5, 360 * uniform());
      const double off = std::pow(10.0, -16 + 6 * uniform());
      for (int k = 0; k < 9; ++k) c.R.data()[k] += off * (uniform() - 0.5);
      c.t = Vec3(0, 0, 780);
      m.view_cams.push_back(c);
      m.domain.views.push_back({-40 + 0.64 * i, 0, 1000});
    }
    const std::vector<std::uint8_t> blob = encode_blob(m);
    EXPECT_EQ(encode_blob(decode_blob(blob)), blob);
  }
}

TEST(RoundTrip, GoldenBlobsReencodeToTheSameBytes) {
  for (const char* name : kGoldenNames) {
    SCOPED_TRACE(name);
    const std::vector<std::uint8_t> blob = golden_blob(name);
    const Model m = decode_blob(blob);
    EXPECT_EQ(encode_blob(m), blob);
  }
}

TEST(Layout, HeaderAndSectionsAsInTheSpec) {
  const std::vector<std::uint8_t> b = encode_blob(make_model(ModelKind::M3));
  const std::uint8_t magic[8] = {0x89, 0x43, 0x41, 0x52, 0x4D, 0x0D, 0x0A, 0x1A};
  EXPECT_EQ(std::memcmp(b.data(), magic, 8), 0);
  EXPECT_EQ(b[8] | (b[9] << 8), 1);
  EXPECT_EQ(b[10] | (b[11] << 8), 0);
  EXPECT_EQ(get_u32(b, 12), b.size());
  EXPECT_EQ(get_u32(b, 16), 6u);  // MODL KINE INTR PPOL DOMN META
  EXPECT_EQ(std::memcmp(&b[24], "MODL", 4), 0);
  const std::size_t kine = section_at(b, "KINE"), ppol = section_at(b, "PPOL"),
                    meta = section_at(b, "META");
  EXPECT_EQ(get_u32(b, kine + 8), 224u);
  EXPECT_EQ(get_u32(b, ppol + 8), 40u + 8u * (15 + 15));
  EXPECT_EQ(get_u32(b, section_at(b, "DOMN") + 8), 72u + 24u * 3);
  EXPECT_EQ(get_u32(b, meta + 4), 0u);  // META is not critical
  EXPECT_EQ(get_u32(b, kine + 4), 1u);
  // r at KINE + 96, little-endian bit pattern.
  double r;
  std::uint64_t bits = 0;
  for (int i = 7; i >= 0; --i) bits = (bits << 8) | b[kine + 16 + 96 + i];
  std::memcpy(&r, &bits, 8);
  EXPECT_EQ(r, 777.7);
  // created_unix_s = -12345 as i64.
  std::uint64_t t = 0;
  for (int i = 7; i >= 0; --i) t = (t << 8) | b[meta + 16 + i];
  EXPECT_EQ(static_cast<std::int64_t>(t), -12345);
  EXPECT_EQ(get_u32(b, b.size() - 4), crc32(b.data(), b.size() - 4));
}

TEST(Writer, RejectsBadModelsNamingTheField) {
  Model m = make_model(ModelKind::M2);
  m.kin.a = Vec3(0, 1.01, 0);
  expect_write_rejected(m, "KINE.a");

  m = make_model(ModelKind::M2);
  m.kin.E0_t.y() = std::numeric_limits<double>::quiet_NaN();
  expect_write_rejected(m, "KINE.E0_t[1]");

  m = make_model(ModelKind::M2);
  m.kin.Eac(0, 0) += 1e-6;
  expect_write_rejected(m, "KINE.Eac_R");

  m = make_model(ModelKind::M2);
  m.kin.Eac = -Mat3::Identity();  // orthonormal, det -1
  expect_write_rejected(m, "KINE.Eac_R");

  m = make_model(ModelKind::M2);
  m.u0_poly.coef.pop_back();
  expect_write_rejected(m, "PPOL.u0_poly.coef");

  m = make_model(ModelKind::M2);
  m.v0_poly.beta_s = 31;
  expect_write_rejected(m, "PPOL.alpha_c");

  m = make_model(ModelKind::M1);
  m.view_pp.pop_back();
  expect_write_rejected(m, "VIEW.n_rows");

  m = make_model(ModelKind::PerView);
  m.view_cams[1].f = -1;
  expect_write_rejected(m, "VIEW.row[1].f");

  m = make_model(ModelKind::M3);
  m.focal_kind = FocalKind::Fixed;
  expect_write_rejected(m, "INTR.focal_kind");

  m = make_model(ModelKind::M3);
  m.delta_mm = -950;
  expect_write_rejected(m, "INTR.delta_mm");

  m = make_model(ModelKind::Dumay);
  m.u0_poly = make_model(ModelKind::M2).u0_poly;
  m.v0_poly = make_model(ModelKind::M2).v0_poly;
  expect_write_rejected(m, "PPOL.deg_u");

  m = make_model(ModelKind::M2);
  m.domain.views.clear();
  expect_write_rejected(m, "DOMN.n_views");

  m = make_model(ModelKind::M2);
  m.domain.alpha_min_deg = 60;
  expect_write_rejected(m, "DOMN.alpha_min_deg");

  m = make_model(ModelKind::M2);
  m.meta.device = std::string(256, 'x');
  expect_write_rejected(m, "META.device");

  m = make_model(ModelKind::M2);
  m.meta.phantom = "\xff";
  expect_write_rejected(m, "META.phantom");

  m = make_model(ModelKind::M2);
  m.flags = 8;  // bit 3: reserved (bits 1, 2 are the read-out, 1.2)
  expect_write_rejected(m, "MODL.flags");
  m.flags = kModelMirroredU | kModelMirroredV;  // a half turn: written as proper
  expect_write_rejected(m, "MODL.flags");

  m = make_model(ModelKind::M2);
  m.image_width = 70000;
  expect_write_rejected(m, "MODL.image_width");
}

TEST(Reader, RejectsEveryTruncation) {
  const std::vector<std::uint8_t> blob = golden_blob("m3_deg4");
  for (std::size_t n = 0; n < blob.size(); ++n) {
    std::vector<std::uint8_t> cut(blob.begin(), blob.begin() + n);
    EXPECT_THROW(decode_blob(cut.data(), cut.size()), BlobError) << "length " << n;
  }
}

TEST(Reader, RejectsEverySingleBitFlip) {
  for (const char* name : kGoldenNames) {
    const std::vector<std::uint8_t> blob = golden_blob(name);
    std::size_t accepted = 0;
    for (std::size_t bit = 0; bit < 8 * blob.size(); ++bit) {
      std::vector<std::uint8_t> b = blob;
      b[bit / 8] ^= static_cast<std::uint8_t>(1u << (bit % 8));
      try {
        decode_blob(b);
        ++accepted;
      } catch (const BlobError&) {
      }
    }
    EXPECT_EQ(accepted, 0u) << name;
  }
}

TEST(Reader, RejectsBadFieldsAtTheirOffsets) {
  const std::vector<std::uint8_t> good = encode_blob(make_model(ModelKind::M3));
  auto edited = [&](const std::function<void(std::vector<std::uint8_t>&)>& edit) {
    std::vector<std::uint8_t> b = good;
    edit(b);
    fix_crc(b);
    return b;
  };
  const std::size_t kine = section_at(good, "KINE") + 16, domn = section_at(good, "DOMN") + 16;
  const std::size_t ppol = section_at(good, "PPOL") + 16, meta = section_at(good, "META");

  expect_rejected(edited([](auto& b) { set_u16(b, 8, 2); }), 8, "version_major");
  std::vector<std::uint8_t> bad_crc = good;
  bad_crc.at(bad_crc.size() - 1) ^= 1;
  expect_rejected(bad_crc, good.size() - 4, "crc32");
  expect_rejected(edited([](auto& b) { set_u32(b, 20, 1); }), 20, "reserved");
  expect_rejected(edited([&](auto& b) { set_f64(b, kine + 96, -1.0); }), kine + 96, "KINE.r");
  expect_rejected(edited([&](auto& b) { set_f64(b, kine + 112, 1.1); }), kine + 104, "KINE.a");
  expect_rejected(edited([&](auto& b) { set_f64(b, kine + 152, 1.0 + 1e-6); }), kine + 152,
                  "KINE.Eac_R");
  expect_rejected(
      edited([&](auto& b) { set_f64(b, kine + 80, std::numeric_limits<double>::infinity()); }),
      kine + 80, "KINE.E0_t[1]");
  expect_rejected(edited([&](auto& b) { set_u32(b, ppol, 7); }), ppol, "PPOL.deg_u");
  expect_rejected(edited([&](auto& b) { set_u32(b, ppol, 3); }), ppol - 8, "PPOL.payload_size");
  expect_rejected(edited([&](auto& b) { set_f64(b, ppol + 16, 0.0); }), ppol + 16, "PPOL.alpha_s");
  expect_rejected(edited([&](auto& b) { set_u32(b, domn + 68, 5); }), domn + 68, "DOMN.reserved");
  expect_rejected(edited([&](auto& b) { set_u32(b, domn + 64, 0); }), domn + 64, "DOMN.n_views");
  expect_rejected(edited([&](auto& b) { set_u32(b, domn + 64, 2); }), domn - 8,
                  "DOMN.payload_size");
  expect_rejected(edited([&](auto& b) { set_f64(b, domn, 99.0); }), domn, "DOMN.alpha_min_deg");
  expect_rejected(edited([&](auto& b) { set_u32(b, meta + 4, 1); }), meta + 4,
                  "META.flags");  // critical bit
  expect_rejected(edited([&](auto& b) { set_u32(b, meta + 12, 1); }), meta + 12, "META.reserved");
  expect_rejected(edited([&](auto& b) { set_u32(b, 24 + 16 + 4, 8); }), 24 + 16 + 4, "MODL.flags");
  expect_rejected(edited([&](auto& b) { set_u32(b, 24 + 16 + 4, 6); }), 24 + 16 + 4, "MODL.flags");
  expect_rejected(edited([&](auto& b) { set_u32(b, 24 + 16, 1); }), section_at(good, "PPOL"),
                  "tag");  // M1 + PPOL
  expect_rejected(edited([&](auto& b) { set_u32(b, 16, get_u32(b, 16) - 1); }), meta,
                  "section_count");
  expect_rejected(edited([&](auto& b) { std::memcpy(&b[section_at(b, "INTR")], "XNTR", 4); }),
                  section_at(good, "INTR"), "tag");  // unknown and critical
  expect_rejected(edited([&](auto& b) { set_u32(b, section_at(b, "INTR") + 16, 1); }),
                  section_at(good, "INTR") + 16, "INTR.focal_kind");  // M3 must be LINEAR_SID

  std::vector<std::uint8_t> dup = good;
  const std::size_t domn_hdr = section_at(good, "DOMN");
  append_section(
      dup, "DOMN", 1,
      std::vector<std::uint8_t>(good.begin() + domn_hdr + 16,
                                good.begin() + domn_hdr + 16 + get_u32(good, domn_hdr + 8)));
  expect_rejected(dup, good.size() - 4, "tag");

  std::vector<std::uint8_t> dist = good;
  append_section(dist, "DIST", 1, {0, 0, 0, 0});  // reserved for 1.1, critical: cannot be ignored
  expect_rejected(dist, good.size() - 4, "tag");
}

TEST(Reader, SkipsUnknownNonCriticalSectionsAndAcceptsANewerMinor) {
  const Model m = make_model(ModelKind::M1);
  std::vector<std::uint8_t> b = encode_blob(m);
  append_section(b, "AUDT", 0, {1, 2, 3, 4, 5});
  set_u16(b, 10, 7);  // version 1.7
  fix_crc(b);
  expect_same_model(decode_blob(b), canonical_model(m));
  // Another unknown tag is skipped too; one tag twice is not.
  append_section(b, "X 1~", 0, {9});
  EXPECT_NO_THROW(decode_blob(b));
  const std::size_t second_audt = b.size() - 4;
  std::vector<std::uint8_t> twice = b;
  append_section(twice, "AUDT", 0, {});
  expect_rejected(twice, second_audt, "tag");
  // A tag byte outside 0x20 .. 0x7E is refused at that byte (section 2.2), known or not.
  append_section(b, "AU\x01T", 0, {});
  expect_rejected(b, second_audt + 2, "tag");
  // Without META (it is optional) the reader still accepts the file.
  std::vector<std::uint8_t> nometa = encode_blob(m);
  const std::size_t meta = section_at(nometa, "META");
  nometa.erase(nometa.begin() + meta, nometa.end() - 4);
  set_u32(nometa, 16, get_u32(nometa, 16) - 1);
  fix_crc(nometa);
  EXPECT_EQ(decode_blob(nometa).meta.device, "");
}

TEST(JsonTwin, ParsesBackWithTheModelsNumbers) {
  for (ModelKind kind : kAllKinds) {
    SCOPED_TRACE(model_kind_name(kind));
    const Model m = canonical_model(make_model(kind));
    const std::string text = blob_to_json(make_model(kind));
    std::unique_ptr<cJSON, void (*)(cJSON*)> root(cJSON_Parse(text.c_str()), cJSON_Delete);
    ASSERT_TRUE(root) << text;
    auto obj = [&](const char* a, const char* b) {
      return cJSON_GetObjectItemCaseSensitive(cJSON_GetObjectItemCaseSensitive(root.get(), a), b);
    };
    auto num = [&](const char* a, const char* b) {
      const cJSON* n = obj(a, b);
      EXPECT_TRUE(cJSON_IsNumber(n)) << a << "." << b;
      return n ? n->valuedouble : std::nan("");
    };
    EXPECT_STREQ(cJSON_GetObjectItemCaseSensitive(root.get(), "format")->valuestring,
                 "carm-model-json");
    EXPECT_STREQ(cJSON_GetObjectItemCaseSensitive(root.get(), "blob_version")->valuestring, "1.0");
    EXPECT_EQ(num("MODL", "model_kind"), static_cast<double>(kind));
    EXPECT_EQ(num("MODL", "pixel_pitch_mm"), m.pixel_pitch_mm);
    EXPECT_EQ(num("DOMN", "sid_tol_mm"), m.domain.sid_tol_mm);
    const cJSON* views = obj("DOMN", "views");
    ASSERT_EQ(cJSON_GetArraySize(views), static_cast<int>(m.domain.views.size()));
    EXPECT_EQ(cJSON_GetArrayItem(cJSON_GetArrayItem(views, 1), 0)->valuedouble,
              m.domain.views[1].alpha_deg);
    if (kind != ModelKind::PerView) {
      const cJSON* e0 = obj("KINE", "E0_R");
      for (int i = 0; i < 9; ++i)
        EXPECT_EQ(cJSON_GetArrayItem(e0, i)->valuedouble, m.kin.E0_R(i / 3, i % 3));
      const cJSON* a = obj("KINE", "a");
      for (int i = 0; i < 3; ++i) EXPECT_EQ(cJSON_GetArrayItem(a, i)->valuedouble, m.kin.a[i]);
      EXPECT_EQ(num("KINE", "r"), m.kin.r);
      if (m.focal_kind == FocalKind::Fixed) {
        EXPECT_EQ(num("INTR", "f_px"), m.f_px);
      } else {
        EXPECT_EQ(num("INTR", "delta_mm"), m.delta_mm);
      }
    } else {
      EXPECT_EQ(cJSON_GetObjectItemCaseSensitive(root.get(), "KINE"), nullptr);
      const cJSON* row = cJSON_GetArrayItem(obj("VIEW", "rows"), 2);
      const cJSON* R = cJSON_GetObjectItemCaseSensitive(row, "R");
      for (int i = 0; i < 9; ++i)
        EXPECT_EQ(cJSON_GetArrayItem(R, i)->valuedouble, m.view_cams[2].R(i / 3, i % 3));
    }
    if (m.kind == ModelKind::M2 || m.kind == ModelKind::M3) {
      const cJSON* b_j = obj("PPOL", "b_j");
      ASSERT_EQ(cJSON_GetArraySize(b_j), static_cast<int>(m.v0_poly.coef.size()));
      for (int j = 0; j < cJSON_GetArraySize(b_j); ++j)
        EXPECT_EQ(cJSON_GetArrayItem(b_j, j)->valuedouble, m.v0_poly.coef[j]);
    }
    if (m.kind == ModelKind::M1) {
      const cJSON* row = cJSON_GetArrayItem(obj("VIEW", "rows"), 1);
      EXPECT_EQ(cJSON_GetObjectItemCaseSensitive(row, "v0")->valuedouble, m.view_pp[1].y());
    }
    EXPECT_EQ(num("META", "created_unix_s"), -12345.0);
    EXPECT_STREQ(obj("META", "dataset_sha256")->valuestring,
                 "ab00000000000000000000000000000000000000000000000000000000000001");
    EXPECT_STREQ(obj("META", "fitter_version")->valuestring, "carm 0.1.0");
  }
}

TEST(WriteModelFiles, WritesBothOrNothing) {
  namespace fs = std::filesystem;
  const fs::path dir = fs::temp_directory_path() / ("carm_blob_test_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const Model m = make_model(ModelKind::M3);
  write_model_files(m, (dir / "model.carm").string());
  EXPECT_EQ(read_file_bytes((dir / "model.carm").string()), encode_blob(m));
  const std::vector<std::uint8_t> json = read_file_bytes((dir / "model.json").string());
  EXPECT_EQ(std::string(json.begin(), json.end()), blob_to_json(m));

  // A bad model leaves the earlier files untouched and no temp files behind.
  Model bad = m;
  bad.kin.r = 0;
  EXPECT_THROW(write_model_files(bad, (dir / "model.carm").string()), BlobError);
  EXPECT_EQ(read_file_bytes((dir / "model.carm").string()), encode_blob(m));
  EXPECT_THROW(write_model_files(bad, (dir / "other.carm").string()), BlobError);
  EXPECT_THROW(write_model_files(m, (dir / "no_such_dir" / "x.carm").string()), std::runtime_error);
  EXPECT_THROW(write_model_files(m, (dir / "model.bin").string()), std::invalid_argument);
  std::size_t files = 0;
  for (const auto& e : fs::directory_iterator(dir)) {
    ++files;
    EXPECT_TRUE(e.path().filename() == "model.carm" || e.path().filename() == "model.json")
        << e.path();
  }
  EXPECT_EQ(files, 2u);
  fs::remove_all(dir);
}
