#include "util/output_set.hpp"

#include <fcntl.h>
#include <pthread.h>
#include <signal.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <climits>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <set>

namespace carm::fit {

namespace fs = std::filesystem;

namespace {

// The states a set moves through; the signal handler reads them (lock-free atomics).
// kHeld: the set's thread is changing the disk and the handler's lists together (taking
// the lock, renaming); a signal waits until they agree again.
enum State : int { kIdle, kWriting, kHeld, kCleaning, kDone };
constexpr int kSignals[] = {SIGINT, SIGTERM, SIGHUP};

std::string errno_text(int err) { return std::strerror(err); }

void add_once(std::vector<std::string>* names, const std::string& n) {
  if (std::find(names->begin(), names->end(), n) == names->end()) names->push_back(n);
}

std::string join(const std::vector<std::string>& names) {
  std::string s;
  for (std::size_t i = 0; i < names.size(); ++i)
    s += (i == 0 ? "" : (i + 1 == names.size() ? " and " : ", ")) + names[i];
  return s;
}

std::string folder_of(const std::string& path) {
  const std::string p = fs::path(path).parent_path().string();
  return p.empty() ? "." : p;
}

std::string name_of(const std::string& path) { return fs::path(path).filename().string(); }

// `path` absolute with every existing prefix resolved (symlinks followed) and the rest
// normalised, so a file that does not exist yet still gets one spelling. Not normalised
// before: "link/.." is the link target's parent, as the kernel reads it.
std::string resolve(const std::string& path) {
  std::error_code ec;
  fs::path p = fs::absolute(path, ec);
  fs::path tail;
  while (!p.empty()) {
    char buf[PATH_MAX];
    if (::realpath(p.c_str(), buf))  // (path / "" would add a trailing separator)
      return tail.empty() ? std::string(buf) : (fs::path(buf) / tail).lexically_normal().string();
    if (p == p.root_path()) break;
    tail = tail.empty() ? p.filename() : p.filename() / tail;
    p = p.parent_path();
  }
  return tail.empty() ? p.string() : (p / tail).lexically_normal().string();
}

// True when `dir` is `folder` or inside it, by whole names ("out2" is not in "out").
bool is_within(const std::string& dir, const std::string& folder) {
  const std::string d = resolve(dir);
  std::string f = resolve(folder);
  while (f.size() > 1 && f.back() == '/') f.pop_back();
  return d.rfind(f, 0) == 0 && (d.size() == f.size() || d[f.size()] == '/' || f == "/");
}

// Where a path's directory entry is (its folder resolved, the name kept: a symlink is
// not followed) and where it leads (followed), plus the file's identity when it exists.
struct Identity {
  std::string entry, target;
  bool exists = false;
  dev_t dev = 0;
  ino_t ino = 0;
};

Identity identify(const std::string& path) {
  Identity id;
  const std::string name = name_of(path);
  id.entry = (fs::path(resolve(folder_of(path))) / name).lexically_normal().string();
  id.target = resolve(path);
  struct stat st;
  if (::stat(path.c_str(), &st) == 0) {
    id.exists = true;
    id.dev = st.st_dev;
    id.ino = st.st_ino;
  }
  return id;
}

void write_all(int fd, const std::uint8_t* data, std::size_t size) {
  std::size_t done = 0;
  while (done < size) {
    const ssize_t n = ::write(fd, data + done, size - done);
    if (n < 0) {
      if (errno == EINTR) continue;
      throw errno;
    }
    done += static_cast<std::size_t>(n);
  }
}

void fsync_folder(const std::string& dir) {
  const int fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd < 0) throw errno;
  const int r = ::fsync(fd);
  const int err = errno;
  ::close(fd);
  // Some file systems cannot fsync a folder; the renames are then as durable as they get.
  if (r != 0 && err != EINVAL && err != ENOTSUP) throw err;
}

const char* signal_name(int signo) {
  switch (signo) {
    case SIGINT: return "SIGINT";
    case SIGTERM: return "SIGTERM";
    case SIGHUP: return "SIGHUP";
    default: return "a signal";
  }
}

}  // namespace

struct OutputSet::Impl {
  struct Input {
    std::string path, what;
  };
  struct Output {
    std::string path, what, option;
    std::string temp;  // empty until written
    bool existed = false;
  };

  std::string tool;
  std::vector<Input> inputs;
  std::vector<Output> outputs;  // `existed`: at the time the set was armed
  std::vector<std::string> folders;
  std::vector<Input> retired;  // removed by commit() when present
  std::vector<std::string> removed;  // what commit() removed of them
  bool committed = false;
  std::string partial_line;  // set when a failed commit could not restore the old set
  std::string flush_warning;  // set when the folder fsync after the renames failed

  // Lock.
  int lock_fd = -1;
  std::string lock_path;

  // What the signal handler removes: fixed storage, filled before the handler can see it.
  std::vector<std::unique_ptr<char[]>> owned;  // the strings the slots point at
  std::unique_ptr<std::atomic<const char*>[]> file_slots;  // sized when armed
  std::size_t n_slots = 0;
  std::atomic<std::size_t> n_files{0};
  std::vector<const char*> created_dirs;  // deepest last
  std::atomic<std::size_t> n_dirs{0};
  std::atomic<const char*> lock_slot{nullptr};
  std::atomic<int> state{kIdle};
  std::atomic<int> deferred{0};
  std::string msg_nothing, msg_done;  // the handler's lines, built when armed
  bool armed = false;
  struct sigaction old_actions[3];

  const char* keep(const std::string& s) {
    owned.emplace_back(new char[s.size() + 1]);
    std::memcpy(owned.back().get(), s.c_str(), s.size() + 1);
    return owned.back().get();
  }
  bool hold(sigset_t* old_mask);
  void release(int next, const sigset_t& old_mask);
  void create_folders();
  void take_lock_file();
  void write_lock_note();
  void track_file(const std::string& path);
  void remove_tracked_files();
  void remove_created_dirs();
  void arm();
  void disarm();
  Output& find(const std::string& path);
  std::string temp_for(const std::string& path);
  void existed_snapshot();
  std::string nothing_line() const;
  Output& begin_temp(const std::string& path);  // names and tracks the temp of `path`
  void finish_temp(Output& o, int fd);
};

namespace {
std::atomic<OutputSet::Impl*> g_active{nullptr};

// Async-signal-safe: atomics, unlink, rmdir, write, _exit only.
void signal_safe_cleanup(OutputSet::Impl* s) {
  const std::size_t n = s->n_files.load();
  for (std::size_t i = 0; i < n; ++i)
    if (const char* p = s->file_slots[i].load()) ::unlink(p);
  if (const char* l = s->lock_slot.load()) ::unlink(l);  // before its folder goes
  const std::size_t d = s->n_dirs.load();
  for (std::size_t i = d; i-- > 0;) ::rmdir(s->created_dirs[i]);
}

void say_signal(const std::string& line, int signo) {
  // line holds "@" where the signal's name goes; no allocation here.
  const char* name = signal_name(signo);
  const std::size_t at = line.find('@');
  ::ssize_t r = ::write(STDERR_FILENO, line.data(), at);
  r = ::write(STDERR_FILENO, name, std::strlen(name));
  r = ::write(STDERR_FILENO, line.data() + at + 1, line.size() - at - 1);
  (void)r;
}

extern "C" void on_signal(int signo) {
  OutputSet::Impl* s = g_active.load();
  if (!s) _exit(128 + signo);
  int expected = kWriting;
  if (s->state.compare_exchange_strong(expected, kCleaning)) {
    signal_safe_cleanup(s);
    say_signal(s->msg_nothing, signo);
    _exit(128 + signo);
  }
  if (expected == kHeld) {  // another thread is in a held section: it delivers the signal
    s->deferred.store(signo);
    // Unless the section ended before the store and so saw nothing: then deliver it here.
    if (s->state.load() == kHeld || s->deferred.exchange(0) == 0) return;
    on_signal(signo);
    return;
  }
  if (expected == kDone) {
    if (const char* l = s->lock_slot.load()) ::unlink(l);
    say_signal(s->msg_done, signo);
    _exit(128 + signo);
  }
  if (expected == kCleaning) {  // another thread is cleaning up and exiting
    for (;;) ::pause();
  }
  _exit(128 + signo);
}

}  // namespace

// Starts a held section: this thread masks the signals (pthread_sigmask: the others keep
// running), the handler in any other thread defers them. False, signals as they were, when
// the set is not writing (never armed, or committed).
bool OutputSet::Impl::hold(sigset_t* old_mask) {
  sigset_t set;
  sigemptyset(&set);
  for (int sig : kSignals) sigaddset(&set, sig);
  pthread_sigmask(SIG_BLOCK, &set, old_mask);
  int expected = kWriting;
  if (state.compare_exchange_strong(expected, kHeld)) return true;
  if (expected == kCleaning)
    for (;;) ::pause();  // a handler in another thread is cleaning up and exiting
  pthread_sigmask(SIG_SETMASK, old_mask, nullptr);
  return false;
}

// Ends a held section in state `next`; a signal held back meanwhile is delivered now.
void OutputSet::Impl::release(int next, const sigset_t& old_mask) {
  state.store(next);
  pthread_sigmask(SIG_SETMASK, &old_mask, nullptr);  // one held in this thread arrives here
  if (const int signo = deferred.exchange(0)) on_signal(signo);  // one another thread left
}

void OutputSet::Impl::track_file(const std::string& path) {
  const std::size_t i = n_files.load();
  if (i >= n_slots) throw std::logic_error("OutputSet: more temporary files than outputs");
  file_slots[i].store(keep(path));
  n_files.store(i + 1);
}

void OutputSet::Impl::remove_tracked_files() {
  const std::size_t n = n_files.load();
  for (std::size_t i = 0; i < n; ++i)
    if (const char* p = file_slots[i].load()) ::unlink(p);
  n_files.store(0);
}

void OutputSet::Impl::remove_created_dirs() {
  for (std::size_t i = n_dirs.load(); i-- > 0;) ::rmdir(created_dirs[i]);
  n_dirs.store(0);
}

void OutputSet::Impl::arm() {
  if (armed) return;
  armed = true;
  // Room for every temp, its writer's side files, before the handler can look.
  n_slots = 4 * outputs.size() + 8;
  file_slots.reset(new std::atomic<const char*>[n_slots]);
  for (std::size_t i = 0; i < n_slots; ++i) file_slots[i].store(nullptr);
  created_dirs.reserve(256);
  state.store(kWriting);
  std::vector<std::string> older;
  for (const Output& o : outputs)
    if (o.existed) add_once(&older, o.path);
  msg_nothing = tool + ": interrupted (@); " +
                (older.empty() ? std::string("nothing was written.\n")
                               : "nothing was written; the older " + join(older) +
                                     (older.size() == 1 ? " is" : " are") + " unchanged.\n");
  std::vector<std::string> all;
  for (const Output& o : outputs) all.push_back(o.path);
  msg_done = tool + ": interrupted (@) after the outputs were complete: wrote " + join(all) +
             ".\n";
  Impl* none = nullptr;
  if (!g_active.compare_exchange_strong(none, this)) return;  // another set handles signals
  struct sigaction sa;
  std::memset(&sa, 0, sizeof sa);
  sa.sa_handler = on_signal;
  sigemptyset(&sa.sa_mask);
  for (int s : kSignals) sigaddset(&sa.sa_mask, s);
  sa.sa_flags = SA_RESTART;
  for (int i = 0; i < 3; ++i) {
    sigaction(kSignals[i], nullptr, &old_actions[i]);
    // A signal the caller ignores (nohup, a script's background job) stays ignored.
    if (old_actions[i].sa_handler != SIG_IGN) sigaction(kSignals[i], &sa, nullptr);
  }
}

void OutputSet::Impl::disarm() {
  if (!armed) return;
  armed = false;
  if (g_active.load() == this) {
    for (int i = 0; i < 3; ++i) sigaction(kSignals[i], &old_actions[i], nullptr);
    g_active.store(nullptr);
  }
}

OutputSet::Impl::Output& OutputSet::Impl::find(const std::string& path) {
  for (Output& o : outputs)
    if (o.path == path) return o;
  throw std::logic_error("OutputSet: " + path + " was not declared as an output");
}

std::string OutputSet::Impl::temp_for(const std::string& path) {
  static std::atomic<unsigned> counter{0};
  return (fs::path(folder_of(path)) /
          ("." + name_of(path) + ".tmp-" + std::to_string(static_cast<long>(::getpid())) + "-" +
           std::to_string(counter++)))
      .string();
}

void OutputSet::Impl::existed_snapshot() {
  for (Output& o : outputs) {
    struct stat st;
    o.existed = ::lstat(o.path.c_str(), &st) == 0;
  }
}

std::string OutputSet::Impl::nothing_line() const {
  std::vector<std::string> older;  // unchanged until commit(), so what is on disk now
  for (const Output& o : outputs) {
    struct stat st;
    if (::lstat(o.path.c_str(), &st) == 0) add_once(&older, o.path);
  }
  if (older.empty()) return "Nothing was written.";
  return "Nothing was written; the older " + join(older) + (older.size() == 1 ? " is" : " are") +
         " unchanged.";
}

OutputSet::OutputSet(std::string tool) : impl_(std::make_unique<Impl>()) {
  impl_->tool = std::move(tool);
}

OutputSet::~OutputSet() {
  Impl& s = *impl_;
  if (!s.committed) s.remove_tracked_files();
  if (s.lock_fd >= 0) {
    ::unlink(s.lock_path.c_str());  // while still holding it: a waiting run re-checks
    ::close(s.lock_fd);
  }
  if (!s.committed) s.remove_created_dirs();
  s.disarm();
}

void OutputSet::input(const std::string& path, const std::string& what) {
  if (!path.empty()) impl_->inputs.push_back({path, what});
}

void OutputSet::output(const std::string& path, const std::string& what,
                       const std::string& option) {
  Impl::Output o;
  o.path = path;
  o.what = what;
  o.option = option;
  impl_->outputs.push_back(o);
}

void OutputSet::folder(const std::string& dir) { impl_->folders.push_back(dir); }

void OutputSet::retire(const std::string& path, const std::string& what) {
  impl_->retired.push_back({path, what});
}

std::vector<std::string> OutputSet::outputs() const {
  std::vector<std::string> v;
  for (const auto& o : impl_->outputs) v.push_back(o.path);
  return v;
}

bool is_extension_only_name(const std::string& path) {
  const std::string name = name_of(path);
  return name.size() > 1 && name[0] == '.' && name.find('.', 1) == std::string::npos;
}

void OutputSet::check() const {
  const Impl& s = *impl_;
  std::vector<Identity> in_ids;
  for (const auto& in : s.inputs) in_ids.push_back(identify(in.path));
  for (const Impl::Input& r : s.retired) {
    const Identity id = identify(r.path);
    for (std::size_t i = 0; i < in_ids.size(); ++i)
      if (id.entry == in_ids[i].entry || id.target == in_ids[i].target ||
          (id.exists && in_ids[i].exists && id.dev == in_ids[i].dev && id.ino == in_ids[i].ino))
        throw OutputPathError(r.path + ": " + r.what + " of an older run would be removed, but it "
                              "is " + s.inputs[i].what + " " + s.inputs[i].path +
                              "; choose another output folder");
  }
  std::vector<Identity> out_ids;
  for (std::size_t k = 0; k < s.outputs.size(); ++k) {
    const Impl::Output& o = s.outputs[k];
    const std::string advice = o.option.empty() ? "choose another name" : "choose another " + o.option;
    const std::string name = name_of(o.path);
    if (o.path.empty() || name.empty() || name == "." || name == "..")
      throw OutputPathError(o.path + ": " + o.what + " needs a file name, not a folder; " + advice);
    if (is_extension_only_name(o.path))
      throw OutputPathError(o.path + ": " + o.what + " has a name that is only an extension; " +
                            "put a name before it (e.g. model" + name + ")");
    // The folder: it exists and is writable, or a declared folder will create it.
    const std::string dir = folder_of(o.path);
    struct stat st;
    bool planned = false;
    for (const std::string& f : s.folders)
      if (is_within(dir, f)) planned = true;
    std::string probe = dir;
    if (planned) {  // the nearest existing ancestor must be a writable folder
      while (::stat(probe.c_str(), &st) != 0 && probe != "." && probe != "/")
        probe = folder_of(probe);
    }
    if (::stat(probe.c_str(), &st) != 0)
      throw OutputPathError(o.path + ": the folder " + dir + " does not exist; create it, or " +
                            advice);
    if (!S_ISDIR(st.st_mode))
      throw OutputPathError(o.path + ": " + probe + " is not a folder; " + advice);
    if (::access(probe.c_str(), W_OK | X_OK) != 0)
      throw OutputPathError(o.path + ": the folder " + probe + " is not writable; " + advice);
    if (::stat(o.path.c_str(), &st) == 0) {
      if (S_ISDIR(st.st_mode))
        throw OutputPathError(o.path + ": " + o.what + " is an existing folder; " + advice +
                              " (a file name), or move the folder away");
      if (!S_ISREG(st.st_mode))
        throw OutputPathError(o.path + ": " + o.what + " exists and is not a regular file; " +
                              advice);
    }
    const Identity id = identify(o.path);
    for (std::size_t i = 0; i < in_ids.size(); ++i) {
      const Identity& in = in_ids[i];
      const bool same_path = id.entry == in.entry;
      const bool input_link = !same_path && id.entry == in.target;
      const bool output_link = !same_path && !input_link && id.target == in.target;
      const bool same_file = id.exists && in.exists && id.dev == in.dev && id.ino == in.ino;
      if (!same_path && !input_link && !output_link && !same_file) continue;
      const std::string how =
          same_path     ? ""
          : input_link  ? " (a symbolic link to " + o.path + ")"
          : output_link ? " (" + o.path + " is a symbolic link to it)"
                        : " (the same file under another name: a hard link)";
      throw OutputPathError(o.path + ": " + o.what + " would replace " + s.inputs[i].what + " " +
                            s.inputs[i].path + how + "; " + advice);
    }
    for (std::size_t j = 0; j < out_ids.size(); ++j)
      if (id.entry == out_ids[j].entry || id.target == out_ids[j].target)
        throw OutputPathError(o.path + ": " + o.what + " and " + s.outputs[j].what + " (" +
                              s.outputs[j].path + ") are one file; " + advice);
    out_ids.push_back(id);
  }
}

void OutputSet::lock() {
  Impl& s = *impl_;
  if (s.lock_fd >= 0) return;
  check();
  s.existed_snapshot();
  s.arm();
  // Held: a signal between a mkdir (or the lock file's open) and its listing would leave
  // the folder (or the lock file) behind.
  sigset_t old_mask;
  const bool held = s.hold(&old_mask);
  try {
    s.create_folders();
    if (!s.outputs.empty()) s.take_lock_file();
  } catch (...) {
    if (held) s.release(kWriting, old_mask);
    throw;
  }
  if (held) s.release(kWriting, old_mask);
  if (s.lock_fd >= 0) s.write_lock_note();
}

// The declared folders (mkdir -p), each one this run created listed for the cleanup.
void OutputSet::Impl::create_folders() {
  for (const std::string& f : folders) {
    std::vector<std::string> missing;
    struct stat st;
    for (std::string p = f; ::stat(p.c_str(), &st) != 0 && p != "." && p != "/"; p = folder_of(p))
      missing.push_back(p);
    for (std::size_t i = missing.size(); i-- > 0;) {
      if (::mkdir(missing[i].c_str(), 0777) != 0) {
        if (errno == EEXIST) continue;  // another run made it just now: not ours to remove
        throw OutputWriteError(missing[i] + ": cannot create the folder: " + errno_text(errno) +
                               "; check that its parent is writable");
      }
      created_dirs.push_back(keep(missing[i]));
      n_dirs.store(created_dirs.size());
    }
  }
}

// An exclusive flock on `.NAME.lock` beside the first output, refused at once when another
// run holds it.
void OutputSet::Impl::take_lock_file() {
  const std::string& primary = outputs.front().path;
  lock_path = (fs::path(folder_of(primary)) / ("." + name_of(primary) + ".lock")).string();
  for (int attempt = 0; attempt < 100; ++attempt) {
    const int fd = ::open(lock_path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
    if (fd < 0)
      throw OutputWriteError(lock_path + ": cannot create the lock file: " + errno_text(errno) +
                             "; check that the folder is writable");
    if (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
      const int err = errno;
      char buf[256] = {0};
      const ssize_t n = ::pread(fd, buf, sizeof buf - 1, 0);
      ::close(fd);
      std::string who = n > 0 ? std::string(buf, static_cast<std::size_t>(n)) : "";
      while (!who.empty() && (who.back() == '\n' || who.back() == '\r')) who.pop_back();
      if (err == EWOULDBLOCK)
        throw OutputWriteError(primary + ": another run is writing these outputs (" +
                               (who.empty() ? std::string("its pid is not known yet") : who) +
                               "; lock file " + lock_path +
                               "); wait for it to finish, or write elsewhere");
      throw OutputWriteError(lock_path + ": cannot lock: " + errno_text(err));
    }
    // The file may have been unlinked by the run that just finished: lock the one on disk.
    struct stat a, b;
    if (::fstat(fd, &a) == 0 && ::stat(lock_path.c_str(), &b) == 0 && a.st_dev == b.st_dev &&
        a.st_ino == b.st_ino) {
      lock_fd = fd;
      lock_slot.store(keep(lock_path));
      return;
    }
    ::close(fd);
  }
  throw OutputWriteError(lock_path + ": cannot take the lock; run again");
}

// "TOOL, pid N, since T" in the lock file, for the message of a run it refuses.
void OutputSet::Impl::write_lock_note() {
  char when[32] = "";
  const std::time_t now = std::time(nullptr);
  std::tm tm{};
  if (gmtime_r(&now, &tm)) std::strftime(when, sizeof when, "%Y-%m-%d %H:%M:%S UTC", &tm);
  const std::string who = tool + ", pid " + std::to_string(static_cast<long>(::getpid())) +
                          ", since " + when + "\n";
  if (::ftruncate(lock_fd, 0) == 0) {
    try {
      write_all(lock_fd, reinterpret_cast<const std::uint8_t*>(who.data()), who.size());
    } catch (int) {
      // The lock holds without its note; the other run then says "pid not known".
    }
  }
}

void OutputSet::Impl::finish_temp(Output& o, int fd) {
  // close() even when fsync() failed, so that the descriptor is not leaked
  int err = ::fsync(fd) != 0 ? errno : 0;
  if (::close(fd) != 0 && err == 0) err = errno;
  if (err != 0) {
    ::unlink(o.temp.c_str());
    throw OutputWriteError(o.path + ": cannot flush the temporary file " + o.temp + ": " +
                           errno_text(err) + "; check the free space");
  }
}

OutputSet::Impl::Output& OutputSet::Impl::begin_temp(const std::string& path) {
  Output& o = find(path);
  if (!o.temp.empty()) throw std::logic_error("OutputSet: " + path + " written twice");
  if (!armed) {
    existed_snapshot();
    arm();
  }
  o.temp = temp_for(path);
  track_file(o.temp);  // before it exists: a signal from here on removes it
  return o;
}

void OutputSet::write(const std::string& path, const std::vector<std::uint8_t>& bytes) {
  Impl& s = *impl_;
  Impl::Output& o = s.begin_temp(path);
  const int fd = ::open(o.temp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0666);
  if (fd < 0)
    throw OutputWriteError(o.path + ": cannot create the temporary file " + o.temp + ": " +
                           errno_text(errno) + "; check that the folder is writable");
  try {
    write_all(fd, bytes.data(), bytes.size());
  } catch (int err) {
    ::close(fd);
    ::unlink(o.temp.c_str());
    throw OutputWriteError(o.path + ": cannot write the temporary file " + o.temp + ": " +
                           errno_text(err) + "; check the free space");
  }
  s.finish_temp(o, fd);
}

void OutputSet::write(const std::string& path, const std::string& text) {
  write(path, std::vector<std::uint8_t>(text.begin(), text.end()));
}

void OutputSet::write_with(const std::string& path,
                           const std::function<void(const std::string&)>& writer,
                           const std::vector<std::string>& side_suffixes) {
  Impl& s = *impl_;
  Impl::Output& o = s.begin_temp(path);
  for (const std::string& suffix : side_suffixes) s.track_file(o.temp + suffix);
  writer(o.temp);  // throws its own error naming the file; the destructor removes the temp
  const int fd = ::open(o.temp.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0)
    throw OutputWriteError(o.path + ": the temporary file " + o.temp + " was not written: " +
                           errno_text(errno));
  s.finish_temp(o, fd);
}

void OutputSet::commit() {
  Impl& s = *impl_;
  if (s.committed) throw std::logic_error("OutputSet: committed twice");
  if (s.outputs.empty()) {  // nothing to write: done (never armed, nothing to hold)
    s.committed = true;
    return;
  }
  for (const Impl::Output& o : s.outputs)
    if (o.temp.empty()) throw std::logic_error("OutputSet: " + o.path + " was never written");
  // Everything that can be seen before the first rename.
  for (const Impl::Output& o : s.outputs) {
    struct stat st;
    if (::stat(o.path.c_str(), &st) == 0 && S_ISDIR(st.st_mode))
      throw OutputWriteError(o.path + ": " + o.what + " is now a folder; " +
                             (o.option.empty() ? "choose another name" : "choose another " + o.option));
    if (::access(folder_of(o.path).c_str(), W_OK | X_OK) != 0)
      throw OutputWriteError(o.path + ": the folder " + folder_of(o.path) + " is not writable");
  }
  sigset_t old_mask;
  if (!s.hold(&old_mask)) throw std::logic_error("OutputSet: commit() of a set not writing");

  // Older files kept as hard links, so a failed rename can be undone.
  std::vector<std::string> backup(s.outputs.size());
  std::vector<bool> existed(s.outputs.size(), false);
  for (std::size_t i = 0; i < s.outputs.size(); ++i) {
    const Impl::Output& o = s.outputs[i];
    struct stat st;
    if (::lstat(o.path.c_str(), &st) != 0) continue;
    existed[i] = true;
    const std::string b = (fs::path(folder_of(o.path)) /
                           ("." + name_of(o.path) + ".old-" +
                            std::to_string(static_cast<long>(::getpid()))))
                              .string();
    ::unlink(b.c_str());
    if (::link(o.path.c_str(), b.c_str()) == 0) backup[i] = b;  // else: no undo for this one
  }
  auto drop_backups = [&] {
    for (const std::string& b : backup)
      if (!b.empty()) ::unlink(b.c_str());
  };
  std::size_t done = 0;
  int err = 0;
  for (; done < s.outputs.size(); ++done)
    if (::rename(s.outputs[done].temp.c_str(), s.outputs[done].path.c_str()) != 0) {
      err = errno;
      break;
    }
  if (done < s.outputs.size()) {
    const Impl::Output& failed = s.outputs[done];
    std::vector<std::string> stuck, kept;  // new files that could not be undone
    for (std::size_t j = 0; j < done; ++j) {
      const Impl::Output& o = s.outputs[j];
      const bool undone = backup[j].empty() ? (!existed[j] && ::unlink(o.path.c_str()) == 0)
                                            : ::rename(backup[j].c_str(), o.path.c_str()) == 0;
      if (undone) {
        backup[j].clear();
      } else {
        stuck.push_back(o.path);
        if (!backup[j].empty()) kept.push_back("the older " + o.path + " is kept as " + backup[j]);
        backup[j].clear();  // the only copy of the older file now: keep it
      }
    }
    s.remove_tracked_files();
    drop_backups();
    if (!stuck.empty()) {
      std::vector<std::string> untouched;
      for (std::size_t j = done; j < s.outputs.size(); ++j) untouched.push_back(s.outputs[j].path);
      s.partial_line = "Only part of the set was written: " + join(stuck) +
                       (stuck.size() == 1 ? " is" : " are") + " new, " + join(untouched) +
                       (untouched.size() == 1 ? " was" : " were") +
                       " not written" + (kept.empty() ? "" : "; " + join(kept)) +
                       "; run again to write them together.";
    }
    s.release(kWriting, old_mask);
    throw OutputWriteError(failed.path + ": cannot rename the temporary file " + failed.temp +
                           " into place: " + errno_text(err) +
                           (stuck.empty() ? "; the files already renamed were put back" : ""));
  }
  s.n_files.store(0);  // the temps are the targets now
  for (const Impl::Input& r : s.retired)  // still held: the stale member goes with the renames
    if (::unlink(r.path.c_str()) == 0) s.removed.push_back(r.path);
  std::string flush_error;
  std::set<std::string> dirs;
  for (const Impl::Output& o : s.outputs) dirs.insert(folder_of(o.path));
  for (const std::string& r : s.removed) dirs.insert(folder_of(r));
  for (const std::string& d : dirs) {
    try {
      fsync_folder(d);
    } catch (int e) {
      flush_error = d + ": " + errno_text(e);
    }
  }
  drop_backups();
  s.committed = true;
  if (!flush_error.empty())
    s.flush_warning = " (renamed into place, but the folder could not be flushed to disk: " +
                      flush_error + "; a power cut now may lose them)";
  s.n_dirs.store(0);  // the folders hold the new set: keep them
  s.release(kDone, old_mask);
}

std::string OutputSet::written_line() const {
  const Impl& s = *impl_;
  if (s.committed)
    return "Wrote " + join(outputs()) + s.flush_warning +
           (s.removed.empty() ? "" : "; removed the older " + join(s.removed) +
                                         ", which this run's set does not include") +
           ".";
  if (!s.partial_line.empty()) return s.partial_line;
  return s.nothing_line();
}

}  // namespace carm::fit
