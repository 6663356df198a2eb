// The writer and the default C runtime agree on what can be loaded: the limits of
// fitter/blob/blob.hpp equal carm.h's, every blob the writer writes at a limit loads in
// carm_load, and one view more (or an angle past one turn, or a META string the readers
// refuse) is refused by the writer, naming the field, the kind, the count and the limit.
#include <carm/carm.h>
#include <gtest/gtest.h>

#include <string>

#include "blob/blob.hpp"
#include "util/file_io.hpp"

using namespace carm::fit;

static_assert(kBlobMaxViews == CARM_MAX_VIEWS, "blob.hpp and carm.h disagree");
static_assert(kBlobMaxM1Views == CARM_MAX_M1_VIEWS, "blob.hpp and carm.h disagree");
static_assert(kBlobMaxPerViewViews == CARM_MAX_PER_VIEW_VIEWS, "blob.hpp and carm.h disagree");
static_assert(kBlobMaxPolyDegree == CARM_MAX_POLY_DEGREE, "blob.hpp and carm.h disagree");
static_assert(kBlobMaxStringBytes == 255, "the format's META string limit (section 3.7)");

namespace {

Model golden(const std::string& name) {
  return decode_blob(read_file_bytes(std::string(CARM_GOLDEN_DIR) + "/" + name + ".carm"));
}

// The golden model with its views repeated up to n (angles shifted so they stay distinct).
Model with_views(Model m, std::size_t n) {
  const std::size_t n0 = m.domain.views.size();
  for (std::size_t i = n0; i < n; ++i) {
    ViewKey v = m.domain.views[i % n0];
    v.alpha_deg = std::fmod(v.alpha_deg + 0.01 * static_cast<double>(i), 180.0);
    m.domain.views.push_back(v);
    if (m.kind == ModelKind::M1) m.view_pp.push_back(m.view_pp[i % n0]);
    if (m.kind == ModelKind::PerView) m.view_cams.push_back(m.view_cams[i % n0]);
  }
  return m;
}

carm_status runtime_load(const std::vector<std::uint8_t>& blob) {
  static carm_model rt;  // 20 KiB
  std::size_t bad = 0;
  return carm_load(&rt, blob.data(), blob.size(), &bad);
}

void expect_refused(const Model& m, const std::string& field, const std::string& words) {
  try {
    encode_blob(m);
    ADD_FAILURE() << "wrote a model bad in " << field;
  } catch (const BlobError& e) {
    EXPECT_EQ(e.field(), field) << e.what();
    EXPECT_NE(std::string(e.what()).find(words), std::string::npos) << e.what();
  }
}

}  // namespace

TEST(BlobWriterLimits, ThePapersAndTheDemosProtocolsFit) {
  EXPECT_GE(kBlobMaxPerViewViews, 112u);  // the demo: 112 views at two SIDs
  EXPECT_GE(kBlobMaxM1Views, 112u);
  for (const char* name : {"per_view", "m1_12views"})
    for (std::size_t n : {std::size_t{56}, std::size_t{112}}) {
      const std::vector<std::uint8_t> blob = encode_blob(with_views(golden(name), n));
      EXPECT_EQ(runtime_load(blob), CARM_OK) << name << " with " << n << " views";
    }
}

TEST(BlobWriterLimits, WriterRefusesWhatTheDefaultRuntimeCannotLoad) {
  for (const char* name : {"per_view", "m1_12views"}) {
    const Model base = golden(name);
    const std::size_t limit =
        base.kind == ModelKind::M1 ? kBlobMaxM1Views : kBlobMaxPerViewViews;
    EXPECT_EQ(runtime_load(encode_blob(with_views(base, limit))), CARM_OK) << name;
    const Model over = with_views(base, limit + 1);
    expect_refused(over, "DOMN.n_views",
                   std::string(model_kind_name(base.kind)) + " model of " +
                       std::to_string(limit + 1) + " views exceeds the runtime's limit of " +
                       std::to_string(limit));
  }
  // M2 / M3 keep no view table: any count up to the format's 1024.
  EXPECT_EQ(runtime_load(encode_blob(with_views(golden("m3_deg4"), kBlobMaxViews))), CARM_OK);
}

TEST(BlobWriterLimits, WriterRefusesAnglesPastOneTurnAndStringsTheReadersRefuse) {
  Model m = golden("m2_deg2");
  m.domain.alpha_max_deg = 2.7e155;
  expect_refused(m, "DOMN.alpha_max_deg", "within +-360 degrees");
  m = golden("m2_deg2");
  m.domain.views[0].beta_deg = -361;
  expect_refused(m, "DOMN.views[0].beta_deg", "within +-360 degrees");
  for (const std::string& bad : {std::string("\xC0\x80"), std::string("\xED\xA0\x80"),
                                std::string("ab\0cd", 5), std::string("\xF4\x90\x80\x80")}) {
    m = golden("m2_deg2");
    m.meta.device = bad;
    expect_refused(m, "META.device", "UTF-8");
  }
  m = golden("m2_deg2");
  m.meta.device = std::string(255, 'x');
  EXPECT_EQ(runtime_load(encode_blob(m)), CARM_OK);
  m.meta.device = std::string(256, 'x');
  expect_refused(m, "META.device", "at most 255");
}
