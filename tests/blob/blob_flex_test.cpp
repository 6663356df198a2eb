// Blob 1.1, the FLEX kind: the writer, the C++ reader and the C runtime on hand-built flex
// models (the fitter does not fit them yet). Truth: the models as built, and reference_eval
// (fitter/model), which none of the code under test produced.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>

#include "blob/blob.hpp"
#include "carm/carm.h"
#include "expect_write_rejected.hpp"
#include "util/file_io.hpp"

using namespace carm::fit;

namespace {

// A deterministic LCG: the same models on every platform.
struct Lcg {
  std::uint64_t s;
  double operator()() {  // uniform in [-1, 1)
    s = s * 6364136223846793005ull + 1442695040888963407ull;
    return 2.0 * double(s >> 11) / double(1ull << 53) - 1.0;
  }
};

// A flex model of realistic size on an M3-like chain: rotations ~1e-3 rad, translations
// ~1-3 mm, focal ~1e-2, aspect ~3e-3, skew ~2 px, every channel with a random number of terms.
Model make_flex(FlexBasisKind basis, int order, FocalKind focal, std::uint64_t seed) {
  Lcg r{seed};
  Model m;
  m.kind = ModelKind::Flex;
  m.image_width = 1024;
  m.image_height = 1024;
  m.pixel_pitch_mm = 0.308;
  m.kin.E0_R = Eigen::AngleAxisd(0.7, Vec3(0.3, -0.8, 0.5).normalized()).toRotationMatrix();
  m.kin.E0_t = Vec3(5.5, -3.25, -790.0);
  m.kin.r = 785.0;
  m.kin.a = Vec3(0.04, 0.998, -0.02).normalized();
  m.kin.p = Vec3(6.0, 0, 780.0);
  m.kin.Eac = Eigen::AngleAxisd(0.02, Vec3(1, 2, 3).normalized()).toRotationMatrix();
  m.domain = Domain{-60, 75, -40, 40, 900, 1200, 0.5, 1.0, {{0, 0, 1000}, {30, 10, 1100}}};
  m.focal_kind = focal;
  if (focal == FocalKind::LinearSid) {
    m.k_px_per_mm = 3.25;
    m.delta_mm = 12.5;
  } else {
    m.f_px = 3300.0;
    m.sid_cal_mm = 1000.0;
  }
  for (AnglePoly* p : {&m.u0_poly, &m.v0_poly}) {
    p->degree = 2;
    p->alpha_c = 7.5;
    p->alpha_s = 67.5;
    p->beta_s = 40.0;
    p->coef = {511.0 + 3 * r(), 2 * r(), 2 * r(), r(), r(), r()};
  }
  FlexBasis& b = m.flex.basis;
  b.kind = basis;
  b.order = order;
  b.alpha_c = 5.0;
  b.alpha_s = 60.0;
  b.beta_c = -2.0;
  b.beta_s = 35.0;
  b.gravity_ref = Vec3(0.01 * r(), -1.0, 0.02 * r()).normalized();
  b.gravity_axis = m.kin.a;
  const double scale[kFlexChannels] = {1e-3, 1e-3, 1e-3, 2.0, 2.0, 2.0, 1e-2, 3e-3, 2.0};
  const int n_terms = b.term_count();
  for (int c = 0; c < kFlexChannels; ++c) {
    const int n = static_cast<int>((r() + 1.0) / 2.0 * (n_terms + 1));  // 0 .. n_terms
    for (int j = 0; j < std::min(n, n_terms); ++j) m.flex.coef[c].push_back(scale[c] * r());
  }
  m.flex.coef[kFlexRotX].resize(n_terms, 1e-4);  // one channel always full
  m.meta.fitter_version = "blob_flex_test";
  return m;
}

bool same_bits(double a, double b) {
  return std::memcmp(&a, &b, sizeof a) == 0;
}

void expect_same_flex(const FlexTerms& a, const FlexTerms& b) {
  EXPECT_EQ(a.basis.kind, b.basis.kind);
  EXPECT_EQ(a.basis.order, b.basis.order);
  for (auto [x, y] : {std::pair{a.basis.alpha_c, b.basis.alpha_c},
                      {a.basis.alpha_s, b.basis.alpha_s},
                      {a.basis.beta_c, b.basis.beta_c},
                      {a.basis.beta_s, b.basis.beta_s}})
    EXPECT_TRUE(same_bits(x, y));
  for (int i = 0; i < 3; ++i) {
    EXPECT_TRUE(same_bits(a.basis.gravity_ref[i], b.basis.gravity_ref[i]));
    EXPECT_TRUE(same_bits(a.basis.gravity_axis[i], b.basis.gravity_axis[i]));
  }
  for (int c = 0; c < kFlexChannels; ++c) {
    ASSERT_EQ(a.coef[c].size(), b.coef[c].size()) << flex_channel_name(c);
    for (std::size_t j = 0; j < a.coef[c].size(); ++j)
      EXPECT_TRUE(same_bits(a.coef[c][j], b.coef[c][j])) << flex_channel_name(c) << j;
  }
}

// The FLEX payload's offset in a blob written by encode_blob.
std::size_t flex_payload(const std::vector<std::uint8_t>& b) {
  for (std::size_t pos = 24; pos + 16 <= b.size(); ) {
    std::uint32_t size;
    std::memcpy(&size, &b[pos + 8], 4);  // little-endian hosts only: checked below
    if (std::memcmp(&b[pos], "FLEX", 4) == 0) return pos + 16;
    pos += 16 + size;
  }
  return 0;
}

std::vector<std::uint8_t> with_crc(std::vector<std::uint8_t> b) {
  const std::uint32_t c = crc32(b.data(), b.size() - 4);
  for (int i = 0; i < 4; ++i) b[b.size() - 4 + i] = static_cast<std::uint8_t>(c >> (8 * i));
  return b;
}

void expect_read_rejected(const std::vector<std::uint8_t>& b, std::size_t offset,
                          const std::string& field) {
  try {
    decode_blob(b);
    ADD_FAILURE() << "read a blob that is bad in " << field;
  } catch (const BlobError& e) {
    EXPECT_EQ(e.field(), field) << e.what();
    EXPECT_EQ(e.offset(), offset) << e.what();
  }
  carm_model rt;
  std::size_t bad = 0;
  EXPECT_NE(carm_load(&rt, b.data(), b.size(), &bad), CARM_OK) << field;
}

void patch_u32(std::vector<std::uint8_t>& b, std::size_t at, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) b[at + i] = static_cast<std::uint8_t>(v >> (8 * i));
}

const struct {
  FlexBasisKind basis;
  int order;
  FocalKind focal;
} kCases[] = {{FlexBasisKind::Poly, 0, FocalKind::Fixed},     {FlexBasisKind::Poly, 2, FocalKind::LinearSid},
              {FlexBasisKind::Poly, 6, FocalKind::LinearSid}, {FlexBasisKind::Gravity, 0, FocalKind::Fixed},
              {FlexBasisKind::Gravity, 1, FocalKind::Fixed},  {FlexBasisKind::Gravity, 2, FocalKind::LinearSid}};

}  // namespace

TEST(Flex, RoundTripIsBitExactAndVersion11) {
  std::uint64_t seed = 1;
  for (const auto& k : kCases) {
    const Model m = make_flex(k.basis, k.order, k.focal, ++seed);
    const std::vector<std::uint8_t> blob = encode_blob(m);
    EXPECT_EQ(blob[10] | (blob[11] << 8), 1) << "a flex blob is version 1.1";
    const Model back = decode_blob(blob);
    expect_same_flex(back.flex, canonical_model(m).flex);
    EXPECT_EQ(encode_blob(back), blob);
    EXPECT_NE(blob_to_json(m).find("\"blob_version\":\t\"1.1\""), std::string::npos);
  }
  Model m2 = make_flex(FlexBasisKind::Poly, 2, FocalKind::Fixed, 3);
  m2.kind = ModelKind::M2;
  const std::vector<std::uint8_t> b2 = encode_blob(m2);
  EXPECT_EQ(b2[10] | (b2[11] << 8), 0) << "every other kind stays 1.0";
  EXPECT_EQ(flex_payload(b2), 0u) << "FLEX is written for the flex kind only";
}

TEST(Flex, GoldenBlobsReencodeToTheSameBytes) {
  for (const char* name : {"flex_poly", "flex_gravity"}) {
    const std::vector<std::uint8_t> blob =
        read_file_bytes(std::string(CARM_GOLDEN_DIR_V1_1) + "/" + name + ".carm");
    EXPECT_EQ(encode_blob(decode_blob(blob)), blob) << name;
  }
}

TEST(Flex, WriterRejectsBadTermsNamingTheField) {
  Model m = make_flex(FlexBasisKind::Poly, 2, FocalKind::Fixed, 7);
  m.flex.basis.order = 7;
  expect_write_rejected(m, "FLEX.order");
  m = make_flex(FlexBasisKind::Gravity, 2, FocalKind::Fixed, 7);
  m.flex.basis.order = 3;
  expect_write_rejected(m, "FLEX.order");
  m = make_flex(FlexBasisKind::Poly, 1, FocalKind::Fixed, 7);
  m.flex.coef[kFlexSkew].assign(4, 0.5);  // order 1 has 3 terms
  expect_write_rejected(m, "FLEX.coef[skew]");
  m = make_flex(FlexBasisKind::Poly, 1, FocalKind::Fixed, 7);
  m.flex.coef[kFlexRotX][1] = std::numeric_limits<double>::infinity();
  expect_write_rejected(m, "FLEX.coef[rot.x][1]");
  m = make_flex(FlexBasisKind::Gravity, 1, FocalKind::Fixed, 7);
  m.flex.basis.gravity_ref = Vec3(0, -1.01, 0);
  expect_write_rejected(m, "FLEX.gravity_ref");
  m = make_flex(FlexBasisKind::Poly, 1, FocalKind::Fixed, 7);
  m.flex.basis.beta_s = 0;
  expect_write_rejected(m, "FLEX.beta_s");
  m = make_flex(FlexBasisKind::Poly, 1, FocalKind::Fixed, 7);
  m.flex.basis.kind = static_cast<FlexBasisKind>(3);
  expect_write_rejected(m, "FLEX.basis_kind");
}

TEST(Flex, ReadersRejectBadFieldsAtTheirOffsets) {
  const std::vector<std::uint8_t> good =
      encode_blob(make_flex(FlexBasisKind::Poly, 2, FocalKind::LinearSid, 11));
  const std::uint16_t probe = 1;
  ASSERT_EQ(*reinterpret_cast<const std::uint8_t*>(&probe), 1) << "flex_payload reads LE";
  const std::size_t o = flex_payload(good);
  ASSERT_GT(o, 0u);
  std::vector<std::uint8_t> b = good;
  patch_u32(b, o, 3);
  expect_read_rejected(with_crc(b), o, "FLEX.basis_kind");
  b = good;
  patch_u32(b, o + 4, 7);
  expect_read_rejected(with_crc(b), o + 4, "FLEX.order");
  b = good;
  patch_u32(b, o + 88 + 4 * kFlexAspect, 7);  // order 2: 6 terms
  expect_read_rejected(with_crc(b), o + 88 + 4 * kFlexAspect, "FLEX.n_coef[aspect]");
  b = good;
  patch_u32(b, o + 124, 1);
  expect_read_rejected(with_crc(b), o + 124, "FLEX.reserved");
  b = good;
  patch_u32(b, o + 88, 0);  // one count fewer: the payload no longer matches
  expect_read_rejected(with_crc(b), o - 8, "FLEX.payload_size");
  // kind / section consistency: FLEX is forbidden for M3, required for FLEX
  b = good;
  patch_u32(b, 24 + 16, static_cast<std::uint32_t>(ModelKind::M3));
  expect_read_rejected(with_crc(b), o - 16, "tag");
  Model m3 = make_flex(FlexBasisKind::Poly, 2, FocalKind::LinearSid, 11);
  m3.kind = ModelKind::M3;
  b = encode_blob(m3);
  patch_u32(b, 24 + 16, static_cast<std::uint32_t>(ModelKind::Flex));
  expect_read_rejected(with_crc(b), 24 + 16, "MODL.model_kind");
}

// The C runtime against reference_eval on every basis kind and order, over the domain and
// beyond it: the same tolerance as the golden vectors (tests/runtime/check.h).
TEST(Flex, RuntimeAgreesWithReferenceEval) {
  std::uint64_t seed = 100;
  double worst = 0;
  for (const auto& k : kCases) {
    const Model m = decode_blob(encode_blob(make_flex(k.basis, k.order, k.focal, ++seed)));
    const std::vector<std::uint8_t> blob = encode_blob(m);
    carm_model rt;
    ASSERT_EQ(carm_load(&rt, blob.data(), blob.size(), nullptr), CARM_OK);
    carm_info info;
    ASSERT_EQ(carm_get_info(&rt, &info), CARM_OK);
    EXPECT_EQ(info.kind, CARM_KIND_FLEX);
    EXPECT_EQ(info.version_minor, 1u);
    Lcg r{seed};
    for (int q = 0; q < 200; ++q) {
      const double a = 100 * r(), b = 60 * r();
      const double sid = k.focal == FocalKind::Fixed ? 1000.0 : 1050 + 150 * r();
      Pose p;
      ASSERT_EQ(reference_eval(m, a, b, sid, &p), EvalStatus::Ok);
      carm_pose c;
      ASSERT_EQ(carm_eval(&rt, a, b, sid, &c), CARM_OK);
      EXPECT_EQ(c.flags, p.flags);
      for (int i = 0; i < 3; ++i) {
        const double row = p.P.row(i).cwiseAbs().maxCoeff();
        for (int j = 0; j < 4; ++j)
          worst = std::max(worst, std::fabs(c.P[i][j] - p.P(i, j)) / std::max(1.0, row));
        for (int j = 0; j < 3; ++j) {
          worst = std::max(worst, std::fabs(c.K[i][j] - p.K(i, j)) / std::max(1.0, std::fabs(p.K(i, j))));
          worst = std::max(worst, std::fabs(c.R[i][j] - p.R(i, j)));
        }
        const double scale = std::max(1.0, std::fabs(p.detector_centre_w[i]));
        worst = std::max(worst, std::fabs(c.detector_centre_w[i] - p.detector_centre_w[i]) / scale);
        worst = std::max(worst, std::fabs(c.source_w[i] - p.source_w[i]) /
                                    std::max(1.0, std::fabs(p.source_w[i])));
      }
    }
  }
  EXPECT_LE(worst, 1e-9);
  std::printf("flex runtime vs reference_eval: largest scaled error %.3g\n", worst);
}

// Where the focal term drives fx <= 0 the runtime refuses with CARM_ERR_BAD_POSE (the
// reference's Pose would have a negative focal length).
TEST(Flex, RuntimeRefusesANonPositiveFocalLength) {
  Model m = make_flex(FlexBasisKind::Poly, 1, FocalKind::Fixed, 5);
  m.flex.coef[kFlexFocal] = {-0.5, 1.0, 0.0};  // 1 + focal = 0.5 + x: <= 0 for x <= -0.5
  const std::vector<std::uint8_t> blob = encode_blob(m);
  carm_model rt;
  ASSERT_EQ(carm_load(&rt, blob.data(), blob.size(), nullptr), CARM_OK);
  carm_pose c;
  EXPECT_EQ(carm_eval(&rt, 5.0, 0.0, 1000.0, &c), CARM_OK);           // x = 0: fx = f / 2
  EXPECT_EQ(carm_eval(&rt, 5.0 - 60.0, 0.0, 1000.0, &c), CARM_ERR_BAD_POSE);  // x = -1
}
