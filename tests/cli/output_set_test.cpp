// OutputSet (fitter/util/output_set.hpp): refused paths, commit, the checks before the
// first rename, the lock and the cleanup. The tools' end-to-end cases are outputs_e2e.py.
#include "util/output_set.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <sstream>

namespace fs = std::filesystem;
using namespace carm::fit;

namespace {

class OutputSetTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir = fs::temp_directory_path() /
          ("carm_output_set_" + std::to_string(::getpid()) + "_" +
           ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir);
    fs::create_directories(dir);
  }
  void TearDown() override { fs::remove_all(dir); }

  std::string path(const std::string& name) const { return (dir / name).string(); }
  void put(const std::string& name, const std::string& text) const {
    std::ofstream(path(name), std::ios::binary) << text;
  }
  std::string get(const std::string& name) const {
    std::ifstream f(path(name), std::ios::binary);
    std::stringstream s;
    s << f.rdbuf();
    return s.str();
  }
  std::vector<std::string> listing() const {
    std::vector<std::string> v;
    for (const auto& e : fs::directory_iterator(dir)) v.push_back(e.path().filename().string());
    std::sort(v.begin(), v.end());
    return v;
  }
  // The message of the OutputPathError check() throws, or "" when it passes.
  static std::string refusal(const OutputSet& s) {
    try {
      s.check();
    } catch (const OutputPathError& e) {
      return e.what();
    }
    return "";
  }

  fs::path dir;
};

TEST_F(OutputSetTest, RefusesAnOutputThatIsAnInput) {
  put("data.json", "input");
  {
    OutputSet s("test");
    s.input(path("data.json"), "the dataset");
    s.output(path("data.json"), "the twin", "-o");
    EXPECT_NE(refusal(s).find("would replace the dataset"), std::string::npos) << refusal(s);
  }
  fs::create_symlink("data.json", dir / "link.json");
  {
    OutputSet s("test");  // the input given through a symlink
    s.input(path("link.json"), "the dataset");
    s.output(path("data.json"), "the twin", "-o");
    EXPECT_NE(refusal(s).find("link.json"), std::string::npos) << refusal(s);
  }
  {
    OutputSet s("test");  // the output is a symlink to the input
    s.input(path("data.json"), "the dataset");
    s.output(path("link.json"), "the twin", "-o");
    EXPECT_NE(refusal(s).find("symbolic link"), std::string::npos) << refusal(s);
  }
  fs::create_hard_link(dir / "data.json", dir / "hard.json");
  {
    OutputSet s("test");
    s.input(path("data.json"), "the dataset");
    s.output(path("hard.json"), "the twin", "-o");
    EXPECT_NE(refusal(s).find("hard link"), std::string::npos) << refusal(s);
  }
  {
    OutputSet s("test");  // the same file spelled through "sub/.."
    fs::create_directories(dir / "sub");
    s.input(path("data.json"), "the dataset");
    s.output((dir / "sub" / ".." / "data.json").string(), "the twin", "-o");
    EXPECT_NE(refusal(s), "");
  }
  EXPECT_EQ(get("data.json"), "input");
}

TEST_F(OutputSetTest, RefusesBadOutputPaths) {
  fs::create_directories(dir / "folder");
  auto refused = [&](std::vector<std::string> outs) {
    OutputSet s("test");
    for (const std::string& o : outs) s.output(o, "the output", "-o");
    return refusal(s);
  };
  EXPECT_NE(refused({path("a"), path("a")}).find("are one file"), std::string::npos);
  EXPECT_NE(refused({path(".carm")}).find("only an extension"), std::string::npos);
  EXPECT_NE(refused({path("folder")}).find("existing folder"), std::string::npos);
  EXPECT_NE(refused({path("nope/a")}).find("does not exist"), std::string::npos);
  EXPECT_NE(refused({path("folder/")}).find("file name"), std::string::npos);
  EXPECT_EQ(refused({path("a"), path("b"), path(".a.b")}), "");
  EXPECT_TRUE(is_extension_only_name("x/.json"));
  EXPECT_FALSE(is_extension_only_name("x/m.json"));
  EXPECT_FALSE(is_extension_only_name(".m.json"));
}

TEST_F(OutputSetTest, CommitWritesEveryFileAndNothingElse) {
  put("a", "old a");
  {
    OutputSet s("test");
    s.output(path("a"), "a", "-o");
    s.output(path("b"), "b", "-o");
    s.lock();
    EXPECT_EQ(s.written_line(), "Nothing was written; the older " + path("a") + " is unchanged.");
    s.write(path("a"), std::string("new a"));
    s.write(path("b"), std::string("new b"));
    EXPECT_EQ(get("a"), "old a");  // untouched until commit
    s.commit();
    EXPECT_EQ(s.written_line(), "Wrote " + path("a") + " and " + path("b") + ".");
  }
  EXPECT_EQ(get("a"), "new a");
  EXPECT_EQ(get("b"), "new b");
  EXPECT_EQ(listing(), (std::vector<std::string>{"a", "b"}));  // no temp, no lock file
}

TEST_F(OutputSetTest, ATargetThatBecameAFolderStopsTheCommitBeforeAnyRename) {
  put("a", "old a");
  {
    OutputSet s("test");
    s.output(path("a"), "a", "-o");
    s.output(path("b"), "b", "-o");
    s.lock();
    s.write(path("a"), std::string("new a"));
    s.write(path("b"), std::string("new b"));
    fs::create_directories(dir / "b");
    EXPECT_THROW(s.commit(), OutputWriteError);
    EXPECT_EQ(s.written_line(), "Nothing was written; the older " + path("a") + " and " +
                                    path("b") + " are unchanged.");
  }
  EXPECT_EQ(get("a"), "old a");
  EXPECT_EQ(listing(), (std::vector<std::string>{"a", "b"}));
}

TEST_F(OutputSetTest, ASecondWriterIsRefusedAtOnce) {
  OutputSet first("first");
  first.output(path("m.carm"), "the model", "-o");
  first.lock();
  OutputSet second("second");
  second.output(path("m.carm"), "the model", "-o");
  try {
    second.lock();
    FAIL() << "the second lock was granted";
  } catch (const OutputWriteError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find(".m.carm.lock"), std::string::npos) << m;
    EXPECT_NE(m.find("first, pid " + std::to_string(::getpid())), std::string::npos) << m;
  }
}

TEST_F(OutputSetTest, AnUncommittedSetLeavesNoTraceNotEvenItsFolders) {
  {
    OutputSet s("test");
    s.folder(path("new/sub"));
    s.output(path("new/sub/a"), "a", "-o");
    s.lock();
    EXPECT_TRUE(fs::is_directory(dir / "new" / "sub"));
    s.write(path("new/sub/a"), std::string("x"));
  }
  EXPECT_TRUE(listing().empty());
}

}  // namespace
