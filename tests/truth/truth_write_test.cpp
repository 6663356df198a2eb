// The truth file's writer (truth_write.hpp) against its reader: what it writes comes back
// bit for bit, the producers' members land where the format says, closing members are
// parsed (never spliced) and stay exact, and what would make a file the reader refuses or
// a file with two values for one key is refused.
#include "truth/truth.hpp"
#include "truth/truth_write.hpp"

#include "util/json_write.hpp"

#include <cjson/cJSON.h>
#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>
#include <stdexcept>
#include <string>

namespace carm::fit {
namespace {

std::string write_temp(const std::string& name, const std::string& text) {
  const std::string path = ::testing::TempDir() + "carm_truth_write_" + name;
  std::ofstream(path, std::ios::binary) << text;
  return path;
}

// Numbers with no short decimal form: a writer that rounds loses them.
TruthView awkward_view(double shift, bool plate) {
  TruthView v;
  v.alpha_deg = 1.0 / 3.0 + shift;
  v.beta_deg = -0.1 - 0.2 + shift;
  v.sid_mm = 1000.0 + 1e-13 + shift;
  v.plate_on_detector = plate;
  for (int i = 0; i < 12; ++i) v.P(i / 4, i % 4) = (i + 1) / 7.0 + shift * 1e-3;
  v.f_px = 2511.0 / 3.0;
  v.u0_px = 511.5 + 1.0 / 9.0;
  v.v0_px = 0.1 + 0.7;
  return v;
}

void expect_same(const TruthView& a, const TruthView& b) {
  EXPECT_EQ(a.alpha_deg, b.alpha_deg);
  EXPECT_EQ(a.beta_deg, b.beta_deg);
  EXPECT_EQ(a.sid_mm, b.sid_mm);
  EXPECT_EQ(a.plate_on_detector, b.plate_on_detector);
  EXPECT_TRUE(a.P == b.P) << a.P << "\n" << b.P;
  EXPECT_EQ(a.f_px, b.f_px);
  EXPECT_EQ(a.u0_px, b.u0_px);
  EXPECT_EQ(a.v0_px, b.v0_px);
}

TruthFile small_file() {
  TruthFile f;
  f.head = [](cJSON* r) {
    cJSON* carm = cJSON_AddObjectToObject(r, "carm");
    json::add_exact(carm, "seed", 4242);
  };
  f.views.views = {{awkward_view(0, false), nullptr}, {awkward_view(1, true), nullptr}};
  f.views.omitted = {{awkward_view(2, false), nullptr}};
  TruthViewSet h;
  h.members = [](cJSON* o) { json::add_exact(o, "seed", 7); };
  h.views = {{awkward_view(3, false), [](cJSON* o) { json::add_exact(o, "n_behind", 5); }}};
  f.holdout = h;
  return f;
}

json::Tree parse(const std::string& text) {
  json::Tree t(cJSON_Parse(text.c_str()));
  EXPECT_TRUE(t) << text.substr(0, 200);
  return t;
}

TEST(TruthWrite, TheReaderGetsBackEveryValueBitForBit) {
  const TruthFile f = small_file();
  const std::string path = write_temp("roundtrip.json", truth_file_json(f));
  const Truth t = read_truth_json(path);
  ASSERT_EQ(t.views.size(), 2u);
  expect_same(t.views[0], f.views.views[0].view);
  expect_same(t.views[1], f.views.views[1].view);
  ASSERT_EQ(t.holdout.size(), 1u);
  expect_same(t.holdout[0], f.holdout->views[0].view);
  EXPECT_EQ(t.seed, 4242);  // "carm"."seed" of the producer's head
  std::remove(path.c_str());
}

TEST(TruthWrite, MembersGoWhereTheFormatSays) {
  const json::Tree t = parse(truth_file_json(small_file()));
  const cJSON* r = t.get();
  // Top level, in order: format, version, the head, views, omitted_views, holdout.
  const char* order[] = {"format", "version", "carm", "views", "omitted_views", "holdout"};
  const cJSON* item = r->child;
  for (const char* key : order) {
    ASSERT_NE(item, nullptr);
    EXPECT_STREQ(item->string, key);
    item = item->next;
  }
  EXPECT_EQ(item, nullptr);
  EXPECT_STREQ(cJSON_GetObjectItem(r, "format")->valuestring, "carm-sim-truth");
  const cJSON* views = cJSON_GetObjectItem(r, "views");
  EXPECT_EQ(cJSON_GetObjectItem(cJSON_GetArrayItem(views, 1), "index")->valueint, 1);
  EXPECT_STREQ(cJSON_GetObjectItem(cJSON_GetArrayItem(views, 1), "setup")->valuestring,
               "plate-on-detector");
  EXPECT_EQ(cJSON_GetArraySize(cJSON_GetObjectItem(r, "omitted_views")), 1);
  const cJSON* h = cJSON_GetObjectItem(r, "holdout");
  EXPECT_STREQ(h->child->string, "seed");  // the set's members before its views
  const cJSON* hv = cJSON_GetArrayItem(cJSON_GetObjectItem(h, "views"), 0);
  EXPECT_STREQ(hv->child->string, "index");
  const cJSON* last = hv->child;
  while (last->next) last = last->next;
  EXPECT_STREQ(last->string, "n_behind");  // a view's own members after the format's
}

TEST(TruthWrite, ClosingMembersAreParsedAndStayExact) {
  TruthFile f = small_file();
  const double blur = 0.6403124237432849;  // cJSON alone would print 0.640312423743285
  char rendering[200];
  std::snprintf(rendering, sizeof rendering,
                "\"rendering\": {\"blur_sigma_px\": %.17g, \"bits\": 14, \"list\": [%.17g]}",
                blur, 1.0 / 3.0);
  f.tail = {rendering, "\"model\": \"D(p)\",\n \"intensifier\": [{\"k1\": 0.037378312367255105}]"};
  const std::string text = truth_file_json(f);
  const json::Tree t = parse(text);
  const cJSON* r = t.get();
  const cJSON* ren = cJSON_GetObjectItem(r, "rendering");
  ASSERT_NE(ren, nullptr);
  EXPECT_EQ(cJSON_GetObjectItem(ren, "blur_sigma_px")->valuedouble, blur);
  EXPECT_EQ(cJSON_GetObjectItem(ren, "bits")->valuedouble, 14.0);
  EXPECT_EQ(cJSON_GetArrayItem(cJSON_GetObjectItem(ren, "list"), 0)->valuedouble, 1.0 / 3.0);
  const cJSON* q = cJSON_GetArrayItem(cJSON_GetObjectItem(r, "intensifier"), 0);
  EXPECT_EQ(cJSON_GetObjectItem(q, "k1")->valuedouble, 0.037378312367255105);
  const cJSON* last = r->child;
  while (last->next) last = last->next;
  EXPECT_STREQ(last->string, "intensifier");  // after everything else, in the given order
  // The file stays one a reader takes.
  const std::string path = write_temp("closing.json", text);
  EXPECT_EQ(read_truth_json(path).views.size(), 2u);
  std::remove(path.c_str());
}

TEST(TruthWrite, RefusesWhatWouldBreakTheFile) {
  TruthFile f = small_file();
  f.format = "carm-sim";  // the reader wants "-truth"
  EXPECT_THROW(truth_file_json(f), std::invalid_argument);
  f = small_file();
  f.tail = {"\"rendering\": {\"bits\": 14"};  // an unclosed object: never spliced in
  EXPECT_THROW(truth_file_json(f), std::invalid_argument);
  f.tail = {"\"views\": []"};  // a second value for the format's own key
  try {
    truth_file_json(f);
    ADD_FAILURE() << "a duplicate key was written";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("\"views\""), std::string::npos) << e.what();
  }
  f.tail = {"\"a\": 1", "\"a\": 2"};  // two closing members with one key
  EXPECT_THROW(truth_file_json(f), std::invalid_argument);
  f.tail = {"\"a\": 1} {\"b\": 2"};  // text after the object
  EXPECT_THROW(truth_file_json(f), std::invalid_argument);
}

}  // namespace
}  // namespace carm::fit
