// A set of output files that appear together or not at all and never replace an input:
// the one atomic-write helper of the code base (docs/usage.md, "Outputs").
//
//   OutputSet set("carm-fit");
//   set.input("data.json", "the dataset");
//   set.output("m.carm", "the model", "-o");  ...
//   set.check();   // refuses bad output paths before any work: OutputPathError (exit 2)
//   set.lock();    // creates declared folders, locks against a second writer (exit 1)
//   ... work ...
//   set.write("m.carm", bytes);  ...  // every temp file, fsynced
//   set.commit();  // all renamed, folder fsynced; then set.written_line() == "Wrote ..."
//
// Temp files are `.NAME.tmp-PID-K` beside their target; the lock file `.NAME.lock` beside
// the first output. From the first lock() or write() until the set is destroyed, SIGINT,
// SIGTERM and SIGHUP remove the temps, the lock file and the folders lock() created, print
// one line and exit with status 128 + signal; a signal the caller ignores (nohup) stays
// ignored. While the lock is taken and during the renames the signals are held back and
// delivered once the disk and the cleanup lists agree, so an interruption leaves the old
// set or the new one, never a mix, and no folder or lock file of this run. Only SIGKILL or
// a power cut during the renames (microseconds) can leave a mix; an older file is then kept
// as `.NAME.old-PID`.
//
// Not thread-safe: one thread drives a set. Only one set at a time handles signals (the
// first one armed); a set armed while another is active writes the same way but leaves its
// temps behind if the process is killed.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

namespace carm::fit {

// An output path refused before any work: would replace an input, two outputs on one
// path, a name that is only an extension, an existing folder, a missing or unwritable
// folder. Every tool exits 2. The message is "PATH: what is wrong; what to do".
struct OutputPathError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// Writing failed (disk full, a rename refused), or another run holds the lock. Every tool
// exits 1 and then prints OutputSet::written_line(), which says what was written.
struct OutputWriteError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

class OutputSet {
 public:
  // `tool` prefixes the line the signal handler prints ("carm-fit: interrupted ...").
  explicit OutputSet(std::string tool);
  // Unless committed: removes every temp file and every folder lock() created (if empty).
  // Releases the lock and restores the signal handlers.
  ~OutputSet();
  OutputSet(const OutputSet&) = delete;
  OutputSet& operator=(const OutputSet&) = delete;

  // Declarations, before check(). `what` names the file's role in messages ("the
  // dataset", "the report"); `option` is the option that names an output ("-o",
  // "--report"), used in the advice. Declaring after check() is allowed (call check()
  // again before writing).
  void input(const std::string& path, const std::string& what);
  void output(const std::string& path, const std::string& what, const std::string& option);
  // A folder that lock() creates with its parents when it is absent (carm-sim -o OUTDIR).
  void folder(const std::string& dir);
  // A file of an older set that this run's set does not include (carm-sim's holdout.json
  // without --holdout): commit() removes it with the renames, so no stale member is left
  // beside the new ones. check() refuses it when it is an input.
  void retire(const std::string& path, const std::string& what);

  // Throws OutputPathError for the first bad output (rules above). Symlinks are followed:
  // an output that is, or whose folder path leads to, an input's file by path or by
  // (device, inode) is refused, and so is an output that is a symlink to an input.
  void check() const;

  // Creates the declared folders, then takes an exclusive lock on `.NAME.lock` beside the
  // first output. Throws OutputWriteError naming the lock file and the other run (its
  // tool, pid and start time) when another process holds it, or when a folder or the lock
  // file cannot be created. Calls check() first.
  void lock();

  // Writes the temp file of a declared output now (and fsyncs it); the target is untouched
  // until commit(). Throws OutputWriteError naming the file; std::logic_error for a path
  // that was not declared or is written twice.
  void write(const std::string& path, const std::vector<std::uint8_t>& bytes);
  void write(const std::string& path, const std::string& text);
  // For a writer that only takes a file name (DCMTK): `writer(temp)` writes the temp file,
  // which is then fsynced. `side_suffixes`: files the writer may create on its way
  // (temp + suffix), removed on interruption.
  void write_with(const std::string& path, const std::function<void(const std::string&)>& writer,
                  const std::vector<std::string>& side_suffixes = {});

  // Renames every temp file onto its target (signals held back), fsyncs the folders (a
  // failed folder fsync is not an error: the set is in place; written_line() says so).
  // Before the first rename it checks again that no target became a folder. If a rename
  // still fails, the files already renamed are put back (their older copies are kept as
  // hard links until the set is complete), so the old set is restored. Throws
  // OutputWriteError; written_line() then says exactly what is on disk. Every declared
  // output must have been written (std::logic_error otherwise, or on a second commit); a
  // set without outputs commits nothing.
  void commit();

  // "Wrote A, B." after commit(); otherwise "Nothing was written." or "Nothing was
  // written; the older A, B are unchanged." (the outputs that existed at check()), or,
  // after a rollback that failed, which files are new and which are old.
  std::string written_line() const;

  // The declared outputs, in order.
  std::vector<std::string> outputs() const;

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

// True when the file name of `path` is only an extension (".carm", "dir/.json").
bool is_extension_only_name(const std::string& path);

}  // namespace carm::fit
