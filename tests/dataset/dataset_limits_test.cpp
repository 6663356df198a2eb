// The dataset reader's input limits: strict JSON naming the field, the file-size and string
// limits refused by name, unknown keys' values kept out of the tree, and the peak memory of
// a read (measured in a child process, dataset_read_probe) bounded by the file size.
#include <gtest/gtest.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <string>

#include "dataset/dataset.hpp"
#include "dataset/dataset_json.hpp"
#include "dataset_test_doc.hpp"

namespace carm::fit {
namespace {
using namespace test;

std::string base_text() {
  return print(base_doc().get());
}

// base_doc's text with `what` put in place of the first `find` (which must be there).
std::string edited(const std::string& find, const std::string& what) {
  std::string text = base_text();
  const std::size_t at = text.find(find);
  EXPECT_NE(at, std::string::npos) << find;
  return text.replace(at, find.size(), what);
}

TEST(DatasetStrictJson, TrailingGarbageAndASecondObjectAreRefused) {
  std::string path;
  expect_names(error_of(base_text() + "garbage", "trailing", &path), path,
               {"unexpected text after the JSON value"});
  expect_names(error_of(base_text() + base_text(), "two_objects", &path), path,
               {"a second JSON value after the first"});
}

TEST(DatasetStrictJson, LeadingZeroNamesTheField) {
  std::string path;
  const std::string text = edited("\"alpha_deg\":\t10", "\"alpha_deg\":\t-080");
  expect_names(error_of(text, "leading_zero", &path), path,
               {"views[1].alpha_deg: number -080 has a leading zero"});
}

TEST(DatasetStrictJson, NanAndInfinityNameTheField) {
  std::string path;
  for (const char* lit : {"NaN", "Infinity", "-Infinity", "nan"}) {
    const std::string text = edited("\"sid_mm\":\t1000", std::string("\"sid_mm\":\t") + lit);
    expect_names(error_of(text, "nan", &path), path,
                 {"views[0].sid_mm: ", "JSON has no NaN or infinity"});
  }
}

TEST(DatasetLimits, LongStringIsRefusedByPathEvenUnderAnUnknownKey) {
  std::string path;
  const std::string text =
      edited("\"device\"",
             "\"comment\": \"" + std::string(kDatasetMaxStringBytes + 1, 'x') + "\",\n\"device\"");
  expect_names(error_of(text, "long_string", &path), path,
               {"comment: string longer than 4096 bytes (max_string_bytes)"});
  // At the limit: read, with the unknown key warned about.
  const std::string ok =
      edited("\"device\"",
             "\"comment\": \"" + std::string(kDatasetMaxStringBytes, 'x') + "\",\n\"device\"");
  EXPECT_NO_THROW(read_text(ok, "string_at_limit"));
}

TEST(DatasetLimits, UnknownKeysValuesNeverEnterTheTree) {
  const std::string text = edited("\"device\"", "\"extra\": [[1, 2], {\"x\": \"y\"}],\n\"device\"");
  const json::Tree tree = parse_dataset_json(text, "memory.json");
  const cJSON* extra = cJSON_GetObjectItemCaseSensitive(tree.get(), "extra");
  ASSERT_NE(extra, nullptr);
  EXPECT_TRUE(cJSON_IsNull(extra));
  // The known keys are all there, and the dataset reads with the key warned about.
  const Dataset d = dataset_from_json(*tree, "memory.json");
  EXPECT_EQ(d.device, "test");
  bool warned = false;
  for (const std::string& w : d.warnings)
    warned = warned || w.find("\"extra\" ignored") != std::string::npos;
  EXPECT_TRUE(warned);
}

TEST(DatasetLimits, DeepNestingIsRefusedByName) {
  std::string path;
  const std::string deep = std::string(kDatasetMaxDepth, '[') + std::string(kDatasetMaxDepth, ']');
  expect_names(
      error_of(edited("\"device\"", "\"extra\": " + deep + ",\n\"device\""), "deep", &path), path,
      {"extra", "(max_depth)"});
}

// Runs dataset_read_probe MODE FILE; its exit status, its first output line and its peak
// resident memory in bytes.
struct Probe {
  int status = -1;
  std::string line;
  long peak_bytes = 0;
};

Probe run_probe(const char* mode, const std::string& file) {
  const std::string out = temp_path("probe_out.txt");
  Probe p;
  const pid_t pid = fork();
  if (pid == 0) {
    if (!std::freopen(out.c_str(), "w", stdout)) _exit(127);
    execl(DATASET_READ_PROBE, DATASET_READ_PROBE, mode, file.c_str(), static_cast<char*>(nullptr));
    _exit(127);
  }
  int st = 0;
  rusage ru{};
  if (pid < 0 || wait4(pid, &st, 0, &ru) != pid) return p;
  p.status = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  p.peak_bytes = ru.ru_maxrss * 1024L;  // Linux: kilobytes
  if (std::FILE* f = std::fopen(out.c_str(), "r")) {
    char buf[512] = {0};
    if (std::fgets(buf, sizeof buf, f)) p.line = buf;
    std::fclose(f);
  }
  std::remove(out.c_str());
  return p;
}

// A valid dataset with an unknown key holding an array of `bytes` bytes ("0,0,0,...").
// cJSON would make one 64-byte node per 2 bytes of it: 32 times the file.
std::string write_big_ignored_key(std::size_t bytes) {
  const std::string path = temp_path("big_ignored.json");
  const std::string text = base_text();
  const std::size_t brace = text.find('{');
  std::FILE* f = std::fopen(path.c_str(), "wb");
  std::fwrite(text.data(), 1, brace + 1, f);
  std::fputs("\"ignored\": [0", f);
  const std::string chunk = [] {
    std::string c;
    for (int i = 0; i < 32768; ++i) c += ",0";
    return c;
  }();
  for (std::size_t n = 0; n < bytes; n += chunk.size())
    std::fwrite(chunk.data(), 1, chunk.size(), f);
  std::fputs("],\n", f);
  std::fwrite(text.data() + brace + 1, 1, text.size() - brace - 1, f);
  std::fclose(f);
  return path;
}

// The reader's memory is the file plus what it uses: the 48 MB ignored array (about 1.5 GB
// as a cJSON tree) costs about its own size once. Both entry points: read_dataset, and
// carm-fit's read_dataset_input + dataset_from_json.
TEST(DatasetLimits, PeakMemoryOfABigIgnoredKeyIsAboutTheFileSize) {
  constexpr std::size_t kBytes = 48u << 20;
  const std::string path = write_big_ignored_key(kBytes);
  for (const char* mode : {"read", "carm-fit"}) {
    const Probe p = run_probe(mode, path);
    EXPECT_EQ(p.status, 0) << mode << ": " << p.line;
    EXPECT_EQ(p.line, "4 views\n") << mode;
    // The text once, plus a few MB for the program; never a tree of the ignored value.
    EXPECT_LT(p.peak_bytes, static_cast<long>(kBytes + kBytes / 2))
        << mode << ": peak " << p.peak_bytes / (1 << 20) << " MB for a " << (kBytes >> 20)
        << " MB file";
    std::printf("[ %s ] peak RSS %ld MB for a %zu MB ignored key\n", mode, p.peak_bytes >> 20,
                kBytes >> 20);
  }
  std::remove(path.c_str());
}

// A file above kDatasetMaxFileBytes (the 200 MB, sparse here) is refused by its size
// before a byte of it is read.
TEST(DatasetLimits, FileAboveTheLimitIsRefusedBeforeReading) {
  const std::string path = temp_path("huge.json");
  write_file(path, base_text());
  ASSERT_EQ(::truncate(path.c_str(), 200L << 20), 0);
  for (const char* mode : {"read", "carm-fit"}) {
    const Probe p = run_probe(mode, path);
    EXPECT_EQ(p.status, 1) << mode;
    EXPECT_EQ(p.line, path +
                          ": file is 209715200 bytes, above the limit of 67108864 bytes "
                          "(max_file_bytes); is this the right file?\n")
        << mode;
    EXPECT_LT(p.peak_bytes, 32L << 20) << mode;
  }
  std::remove(path.c_str());
}

// carm-fit on a dataset of image-only views (no points: it detects them first) checks the
// angles and SIDs before any image is read: here the images do not even exist.
TEST(DatasetLimits, ImageOnlyViewsAreCheckedBeforeDetection) {
  Json doc = base_doc();
  for (int j = 0; j < 4; ++j) {
    cJSON_DeleteItemFromObject(view(doc.get(), j), "points");
    cJSON_AddStringToObject(view(doc.get(), j), "image", "missing.png");
  }
  set_view_number(doc.get(), 2, "alpha_deg", 1e6);
  const std::string path = temp_path("image_only.json");
  write_file(path, print(doc.get()));
  const Probe p = run_probe("carm-fit", path);
  EXPECT_EQ(p.status, 1);
  EXPECT_EQ(p.line.rfind(path + ": views[2].alpha_deg: 1000000 deg is outside", 0), 0u) << p.line;
  set_view_number(doc.get(), 2, "alpha_deg", 20);  // then the missing image is what is named
  write_file(path, print(doc.get()));
  EXPECT_NE(run_probe("carm-fit", path).line.find("missing.png does not exist"), std::string::npos);
  std::remove(path.c_str());
}

}  // namespace
}  // namespace carm::fit
