// OutputSet (fitter/util/output_set.hpp): refused paths, commit, the checks before the
// first rename, the lock and the cleanup. The tools' end-to-end cases are outputs_e2e.py.
#include "util/output_set.hpp"
#include "util/file_io.hpp"

#include <gtest/gtest.h>
#include <signal.h>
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

// A signal the caller ignores (nohup, a background job of a script) stays ignored while a
// set is armed: a hang-up must not throw away an hour's fit.
TEST_F(OutputSetTest, AnIgnoredSignalStaysIgnored) {
  EXPECT_EXIT(
      {
        ::signal(SIGHUP, SIG_IGN);
        OutputSet s("test");
        s.output(path("m.carm"), "the model", "-o");
        s.lock();
        ::raise(SIGHUP);
        std::_Exit(fs::exists(path(".m.carm.lock")) ? 0 : 3);
      },
      ::testing::ExitedWithCode(0), "");
}

// A set with nothing to write commits nothing, and a second commit is a programming error;
// neither may hang (alarm: the test fails instead of waiting forever).
TEST_F(OutputSetTest, CommitWithoutWritesDoesNotHang) {
  EXPECT_EXIT(
      {
        ::alarm(5);
        write_files_atomic({});
        OutputSet s("test");
        s.output(path("a"), "a", "-o");
        s.write(path("a"), std::string("x"));
        s.commit();
        try {
          s.commit();
        } catch (const std::logic_error&) {
          std::_Exit(0);
        }
        std::_Exit(3);
      },
      ::testing::ExitedWithCode(0), "");
}

// "link/.." is the link's parent as the kernel reads it, not the folder the name is in.
TEST_F(OutputSetTest, ADotDotAfterASymlinkIsResolvedLikeTheKernel) {
  fs::create_directories(dir / "x" / "y");
  fs::create_directories(dir / "sub");
  fs::create_directory_symlink(dir / "x" / "y", dir / "sub" / "link");  // sub/link/.. = x
  OutputSet s("test");
  s.output(path("sub/link/../a"), "the model", "-o");
  s.output(path("x/a"), "the report", "--report");
  EXPECT_NE(refusal(s).find("are one file"), std::string::npos) << refusal(s);
}

// A folder the set creates covers the outputs inside it, not those of a folder whose name
// merely starts the same way ("out2" is not in "out").
TEST_F(OutputSetTest, ADeclaredFolderCoversOnlyItsOwnOutputs) {
  OutputSet s("test");
  s.folder(path("out"));
  s.output(path("out/a"), "a", "-o");
  s.output(path("out2/b"), "b", "-o");
  EXPECT_NE(refusal(s).find("does not exist"), std::string::npos) << refusal(s);
}

}  // namespace
