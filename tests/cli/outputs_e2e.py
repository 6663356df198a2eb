#!/usr/bin/env python3
"""Outputs of every tool: no output replaces an input, a set appears together or not at all.

Usage: outputs_e2e.py CASE --bin DIR --work DIR
Each CASE is one CTest test (docs/usage.md, "Outputs"). Every refused case checks the exit
code, that the message names the file, and that every file that was in the folder before
is byte-identical afterwards and no file was added. The interruption cases run carm-fit and
carm-sim under strace's fault injection: a signal, or an error, at each rename and at each
fsync, and then find the old set or the new set, never a mix, and no temporary file.
Cases that need strace exit 77 (CTest: skipped) with a message when it is missing.
"""
import argparse
import fcntl
import hashlib
import json
import os
import shutil
import subprocess
import sys
import time

import cli_e2e as base  # Env (exe, fresh, sim), check, Failure
from cli_e2e import Failure, check

SKIP = 77
RENAMES = "rename,renameat,renameat2"
FSYNCS = "fsync,fdatasync"
FIT_OUTPUTS = ("model.carm", "model.json", "model.report.json", "model.report.svg")


class Skip(Exception):
    pass


def run(cmd, timeout=120):
    return subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)


def snapshot(d):
    """Every file under d (hidden ones included) -> SHA-256 of its bytes."""
    out = {}
    for root, _, files in os.walk(d):
        for n in files:
            p = os.path.join(root, n)
            if os.path.islink(p):
                out[os.path.relpath(p, d)] = "link:" + os.readlink(p)
            else:
                with open(p, "rb") as f:
                    out[os.path.relpath(p, d)] = hashlib.sha256(f.read()).hexdigest()
    return out


def leftovers(d):
    return [n for n in snapshot(d) if ".tmp" in n or ".old-" in n or n.endswith(".lock")]


class Env(base.Env):
    def refused(self, d, cmd, names, code=2):
        """cmd must exit `code`, name every one of `names`, and change nothing under d."""
        before = snapshot(d)
        p = run(cmd)
        where = "%s\nexit %d\nstdout:\n%s\nstderr:\n%s" % (" ".join(cmd), p.returncode, p.stdout,
                                                           p.stderr)
        check(p.returncode == code, "expected exit %d: %s" % (code, where))
        for n in names:
            check(n in p.stderr, "the message does not name %s: %s" % (n, where))
        check("was written" in p.stderr or "were written" in p.stderr or
              "Nothing was written" in p.stderr, "the message does not say what was written: " + where)
        after = snapshot(d)
        changed = [n for n in before if after.get(n) != before[n]]
        added = [n for n in after if n not in before]
        check(not changed, "files changed by a refused run: %s\n%s" % (changed, where))
        check(not added, "files added by a refused run: %s\n%s" % (added, where))
        return p


def need_strace():
    if not shutil.which("strace"):
        raise Skip("strace is not installed (tools/setup installs it); interruption tests skipped")
    p = run(["strace", "-qq", "-o", os.devnull, "true"])
    if p.returncode != 0:
        raise Skip("strace cannot trace here (ptrace refused: %s)" % p.stderr.strip())


def strace(cmd, log, spec=None, trace=RENAMES + "," + FSYNCS + ",link"):
    args = ["strace", "-f", "-qq", "-o", log, "-e", "trace=" + trace]
    if spec:
        args += ["-e", "inject=" + spec]
    return run(args + cmd)


def calls_in_order(log):
    """The traced calls' names, in order (unfinished/resumed pairs counted once)."""
    out = []
    with open(log) as f:
        for line in f:
            call = line.split(None, 1)[1] if " " in line else line
            if "resumed>" not in call and "(" in call:
                out.append(call.split("(", 1)[0])
    return out


def count_calls(log, names):
    n = 0
    with open(log) as f:
        for line in f:
            call = line.split(None, 1)[1] if " " in line else line
            if any(call.startswith(s + "(") for s in names.split(",")) and "resumed>" not in call:
                n += 1
    return n


# --- a fitted dataset and an older set of the four files ------------------------------
def fit_folder(env, name):
    d = env.fresh(name)
    env.sim(d, "--seed", "3")
    return d


def fit_cmd(env, d, seed):
    return [env.exe("carm-fit"), os.path.join(d, "dataset.json"), "-o",
            os.path.join(d, "model.carm"), "--model", "m1", "--no-baselines", "-q",
            "--seed", str(seed)]


def fit_set(d):
    s = snapshot(d)
    return {n: s.get(n) for n in FIT_OUTPUTS}


def fit_seed(d):
    """The seed the report and the JSON twin record: both must be one run's."""
    with open(os.path.join(d, "model.report.json")) as f:
        a = json.load(f)["seed"]
    with open(os.path.join(d, "model.json")) as f:
        b = json.load(f)["META"]["seed"]
    return a, b


def old_or_new(d, old, what):
    now = fit_set(d)
    same = [n for n in FIT_OUTPUTS if now[n] == old[n]]
    check(len(same) in (0, len(FIT_OUTPUTS)),
          "%s: a mix of old and new files (unchanged: %s)" % (what, same))
    check(all(now[n] for n in FIT_OUTPUTS), "%s: a file of the set is missing" % what)
    check(not leftovers(d), "%s: files left behind: %s" % (what, leftovers(d)))
    return "old" if same else "new"


# --- cases: no output replaces an input ---------------------------------------------
def case_fit_refused(env):
    d = fit_folder(env, "fit_refused")
    ds, truth = os.path.join(d, "dataset.json"), os.path.join(d, "truth.json")
    fit = env.exe("carm-fit")
    # The model's JSON twin would be the dataset.
    env.refused(d, [fit, ds, "-o", os.path.join(d, "dataset.carm")], [ds])
    # --report onto the dataset, onto the truth file; -o truth.carm with --truth truth.json.
    env.refused(d, [fit, ds, "-o", os.path.join(d, "m.carm"), "--report", ds], [ds])
    env.refused(d, [fit, ds, "-o", os.path.join(d, "m.carm"), "--truth", truth,
                    "--report", truth], [truth])
    env.refused(d, [fit, ds, "-o", os.path.join(d, "truth.carm"), "--truth", truth], [truth])
    # A symlinked input, a symlinked output, a hard link.
    os.symlink("dataset.json", os.path.join(d, "link.json"))
    env.refused(d, [fit, os.path.join(d, "link.json"), "-o", os.path.join(d, "dataset.carm")],
                ["dataset.json", "link.json"])
    os.symlink("dataset.json", os.path.join(d, "twin.json"))
    env.refused(d, [fit, ds, "-o", os.path.join(d, "twin.carm")], ["twin.json", ds])
    os.link(ds, os.path.join(d, "hard.json"))
    env.refused(d, [fit, ds, "-o", os.path.join(d, "hard.carm")], ["hard.json", ds])
    # Names that are only an extension; a missing folder.
    env.refused(d, [fit, ds, "-o", os.path.join(d, ".carm")], [".carm"])
    env.refused(d, [fit, ds, "-o", os.path.join(d, "nope", "m.carm")], ["nope"])


def case_fit_folder_output(env):
    # An m.json or a --report that is a folder used to leave m.carm written under
    # "Nothing was written."; now refused before any work, nothing written.
    d = fit_folder(env, "fit_folder_output")
    ds = os.path.join(d, "dataset.json")
    os.makedirs(os.path.join(d, "m.json"))
    env.refused(d, [env.exe("carm-fit"), ds, "-o", os.path.join(d, "m.carm")], ["m.json"])
    os.makedirs(os.path.join(d, "r.json"))
    env.refused(d, [env.exe("carm-fit"), ds, "-o", os.path.join(d, "n.carm"), "--report",
                    os.path.join(d, "r.json")], ["r.json"])
    os.makedirs(os.path.join(d, "s.svg"))
    env.refused(d, [env.exe("carm-fit"), ds, "-o", os.path.join(d, "n.carm"), "--report",
                    os.path.join(d, "s.json")], ["s.svg"])


def images_folder(env, name, views="0:0,20:10"):
    d = env.fresh(name)
    p = run([env.exe("carm-xray-sim"), "-o", d, "--views", views, "--supersample", "1"])
    check(p.returncode == 0, "carm-xray-sim failed:\n" + p.stderr)
    return d


def case_detect_refused(env):
    d = images_folder(env, "detect_refused")
    det = env.exe("carm-detect")
    img, ds = os.path.join(d, "view_000.png"), os.path.join(d, "dataset.json")
    env.refused(d, [det, img, "--alpha", "0", "--beta", "0", "--sid", "1000", "-o", img], [img])
    env.refused(d, [det, img, "-o", ds, "--angles-from", ds], [ds])
    # An overlay onto an input image: view_000_detect.png is an image of the folder.
    shutil.copy(img, os.path.join(d, "view_000_detect.png"))
    env.refused(d, [det, d, "--angles-from", ds, "-o", os.path.join(d, "det.json"),
                    "--draw", d], ["view_000_detect.png"])
    env.refused(d, [det, img, "--angles-from", ds, "-o", os.path.join(d, "det.json"),
                    "--draw", ds], [ds])


def case_board_refused(env):
    d = env.fresh("board_refused")
    board = env.exe("carm-board")
    x = os.path.join(d, "x")
    with open(x, "w") as f:
        f.write("old")
    env.refused(d, [board, "--json", x, "--svg", x], [x])
    b = os.path.join(d, "b.json")
    p = run([board, "--json", b])
    check(p.returncode == 0, "carm-board --json failed:\n" + p.stderr)
    env.refused(d, [board, "--in", b, "--json", b], [b])
    env.refused(d, [board, "--in", b, "--svg", os.path.join(d, ".svg")], [".svg"])
    # Usage errors say what was written too.
    env.refused(d, [board, "--json"], ["--json"])
    env.refused(d, [board, "--bogus"], ["--bogus"])


def case_sim_refused(env):
    d = env.fresh("sim_refused")
    f = os.path.join(d, "afile")
    with open(f, "w") as fh:
        fh.write("old")
    env.refused(d, [env.exe("carm-sim"), "-o", f], ["afile"])
    env.refused(d, [env.exe("carm-xray-sim"), "-o", f, "--views", "0:0"], ["afile"])
    os.makedirs(os.path.join(d, "out", "truth.json"))
    env.refused(d, [env.exe("carm-sim"), "-o", os.path.join(d, "out")], ["truth.json"])


# --- cases: a set appears together or not at all -------------------------------------
def interrupt_sweep(env, d, cmd, old, calls, how, expect_code, expect_set):
    """Injects `how` at each invocation of `calls`; checks the exit code and the set."""
    log = os.path.join(env.work, os.path.basename(d) + ".trace")
    p = strace(cmd, log)
    check(p.returncode == 0, "the clean run failed:\n" + p.stderr)
    new = fit_set(d)
    check(all(new[n] != old[n] for n in FIT_OUTPUTS), "the clean run did not replace every file")
    n = count_calls(log, calls)
    check(n >= 4, "%d calls of %s in a carm-fit run, expected >= 4" % (n, calls))
    # The renames are made durable: the folder is fsynced after the last one.
    order = calls_in_order(log)
    last_rename = max(i for i, c in enumerate(order) if c in RENAMES.split(","))
    check(any(c in FSYNCS.split(",") for c in order[last_rename:]),
          "no fsync after the renames (the folder is not flushed): %s" % order)
    for k in range(1, n + 1):
        # Put the old set back, then interrupt the run at call k.
        for name, data in old_bytes.items():
            with open(os.path.join(d, name), "wb") as f:
                f.write(data)
        p = strace(cmd, log, "%s:%s:when=%d" % (calls, how, k))
        what = "%s at %s #%d" % (how, calls.split(",")[0], k)
        got = old_or_new(d, old, what)
        want_code, want_set = expect_code(k, n), expect_set(k, n)
        check(p.returncode == want_code, "%s: exit %d, expected %d\n%s" %
              (what, p.returncode, want_code, p.stderr))
        check(want_set is None or got == want_set,
              "%s: the %s set is on disk, expected the %s one" % (what, got, want_set))
        check("model.carm" in p.stderr or p.returncode == 0,
              "%s: the message does not name the files:\n%s" % (what, p.stderr))
        print("%s: exit %d, the %s set" % (what, p.returncode, got))


old_bytes = {}


def prepare_old(env, name):
    """An older set whose every file differs from anything a run writes."""
    d = fit_folder(env, name)
    old_bytes.clear()
    for n in FIT_OUTPUTS:
        old_bytes[n] = ("the older %s\n" % n).encode()
        with open(os.path.join(d, n), "wb") as f:
            f.write(old_bytes[n])
    return d, fit_set(d)


# The sweeps: (calls, what is injected, exit code and set expected at call k). A temp
# file's fsync comes before the renames (old set, temps removed), the folder's fsync after
# them; the renames run with the signals held back (the set completes, then the exit).
# A rename that fails puts back the files already renamed (the rollback's own renames
# come after it, and `when=k` fails only call k); a folder fsync that fails after the
# renames is a warning (exit 0, the new set).
def before_renames(k):
    return k <= len(FIT_OUTPUTS)


SWEEPS = {
    "fit_signal_each_rename": (RENAMES, "signal=SIGTERM", lambda k: 143, lambda k: "new"),
    "fit_signal_each_fsync": (FSYNCS, "signal=SIGINT", lambda k: 130,
                              lambda k: "old" if before_renames(k) else "new"),
    "fit_error_each_rename": (RENAMES, "error=EIO", lambda k: 1 if before_renames(k) else 0,
                              lambda k: "old" if before_renames(k) else "new"),
    "fit_error_each_fsync": (FSYNCS, "error=EIO", lambda k: 1 if before_renames(k) else 0,
                             lambda k: "old" if before_renames(k) else "new"),
}


def sweep_case(name):
    calls, how, code, want = SWEEPS[name]

    def case(env):
        need_strace()
        d, old = prepare_old(env, name)
        interrupt_sweep(env, d, fit_cmd(env, d, 2), old, calls, how,
                        lambda k, n: code(k), lambda k, n: want(k))
    return case


def case_fit_lock(env):
    d, old = prepare_old(env, "fit_lock")
    lock = os.path.join(d, ".model.carm.lock")
    # Another process holds the lock: refused at once, exit 1, nothing changed.
    with open(lock, "w") as f:
        fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
        f.write("carm-fit, pid 4242, since a while\n")
        f.flush()
        t0 = time.time()
        p = env.refused(d, fit_cmd(env, d, 2), [".model.carm.lock", "pid 4242"], code=1)
        check(time.time() - t0 < 10, "the second run waited for the lock")
    os.unlink(lock)
    check(fit_set(d) == old, "a refused run changed the set")
    # A stale lock file (a run killed with SIGKILL) does not block.
    open(lock, "w").close()
    p = run(fit_cmd(env, d, 2))
    check(p.returncode == 0, "a stale lock file blocked the run:\n" + p.stderr)
    check(not os.path.exists(lock), "the lock file was left behind")
    # A signal just after the lock file is opened and locked (before the run lists it for
    # its cleanup): exit 143, the older set intact, no lock file left.
    if shutil.which("strace"):
        old = fit_set(d)  # the stale-lock run's set
        p = strace(fit_cmd(env, d, 2), os.path.join(env.work, "fit_lock.trace"),
                   "flock:signal=SIGTERM:when=1", trace="flock")
        check(p.returncode == 143, "SIGTERM at flock: exit %d, expected 143\n%s" %
              (p.returncode, p.stderr))
        check(old_or_new(d, old, "SIGTERM at flock") == "old", "the set changed")


def wait_for_lock(lock, proc):
    """Until the run `proc` holds its lock file (or ends, or 30 s pass)."""
    deadline = time.time() + 30
    while not os.path.exists(lock) and time.time() < deadline and proc.poll() is None:
        time.sleep(0.005)


def case_fit_interrupt_during_fit(env):
    # Ctrl-C while the fit runs (the lock taken, no temp file yet): exit 130, the older set
    # untouched, the lock file removed.
    import signal
    d, old = prepare_old(env, "fit_interrupt")
    cmd = [c for c in fit_cmd(env, d, 2) if c != "--no-baselines"]
    p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    lock = os.path.join(d, ".model.carm.lock")
    wait_for_lock(lock, p)
    check(p.poll() is None, "the run ended before it could be interrupted")
    p.send_signal(signal.SIGINT)
    out, err = p.communicate(timeout=60)
    check(p.returncode == 130, "exit %d after SIGINT, expected 130\n%s" % (p.returncode, err))
    check("interrupted" in err and "model.carm" in err, "the message does not say so:\n" + err)
    check(old_or_new(d, old, "SIGINT during the fit") == "old", "the set changed")


def case_fit_concurrent(env):
    need_strace()
    d, old = prepare_old(env, "fit_concurrent")
    log = os.path.join(env.work, "fit_concurrent.trace")
    # Run 1 (seed 7) is held for 3 s at its first fsync, with the lock taken.
    first = subprocess.Popen(["strace", "-f", "-qq", "-o", log, "-e", "trace=" + FSYNCS,
                              "-e", "inject=%s:delay_enter=3000000:when=1" % FSYNCS]
                             + fit_cmd(env, d, 7), stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE, text=True)
    lock = os.path.join(d, ".model.carm.lock")
    wait_for_lock(lock, first)
    check(os.path.exists(lock), "run 1 took no lock file")
    second = run(fit_cmd(env, d, 8))
    out1, err1 = first.communicate(timeout=120)
    check(second.returncode == 1, "the second run: exit %d, expected 1\n%s" %
          (second.returncode, second.stderr))
    check(".model.carm.lock" in second.stderr and "pid" in second.stderr,
          "the second run's message does not name the lock and the other run:\n" + second.stderr)
    check(first.returncode == 0, "run 1 failed:\n" + err1)
    check(old_or_new(d, old, "two runs") == "new", "run 1's set is not on disk")
    check(fit_seed(d) == (7, 7), "the set is not run 1's: seeds %s" % (fit_seed(d),))


def case_sim_together(env):
    # carm-sim: a new dataset beside an old truth file was possible; now both or neither.
    need_strace()
    d = env.fresh("sim_together")
    out = os.path.join(d, "out")
    env.sim(out, "--seed", "1")
    old = snapshot(out)
    log = os.path.join(env.work, "sim_together.trace")
    # A signal just after the output folder is made: the folder is removed with the rest.
    fresh_out = os.path.join(d, "new", "out")
    p = strace([env.exe("carm-sim"), "-o", fresh_out], log,
               "mkdir,mkdirat:signal=SIGTERM:when=1", trace="mkdir,mkdirat")
    check(p.returncode == 143, "SIGTERM at mkdir: exit %d\n%s" % (p.returncode, p.stderr))
    check(not os.path.exists(os.path.join(d, "new")), "SIGTERM at mkdir left %s behind" %
          os.listdir(d))
    cmd = [env.exe("carm-sim"), "-o", out, "--seed", "2"]
    for how, code in (("signal=SIGTERM", 143), ("error=EIO", 1)):
        for k in (1, 2):
            p = strace(cmd, log, "%s:%s:when=%d" % (RENAMES, how, k))
            now = snapshot(out)
            what = "carm-sim, %s at rename #%d" % (how, k)
            check(p.returncode == code, "%s: exit %d, expected %d\n%s" %
                  (what, p.returncode, code, p.stderr))
            same = [n for n in ("dataset.json", "truth.json") if now.get(n) == old[n]]
            check(len(same) in (0, 2), "%s: a mix (unchanged: %s)" % (what, same))
            check(not leftovers(out), "%s: left behind: %s" % (what, leftovers(out)))
            old = now


def case_sim_stale_holdout(env):
    # A run without --holdout over an older run with it: the older holdout.json (views of
    # another truth) goes with the new set, and the closing line says so.
    d = env.fresh("sim_stale_holdout")
    out = os.path.join(d, "out")
    env.sim(out, "--seed", "1", "--holdout")
    check(os.path.isfile(os.path.join(out, "holdout.json")), "--holdout wrote no holdout.json")
    p = run([env.exe("carm-sim"), "-o", out, "--seed", "2"])
    check(p.returncode == 0, "the second run failed:\n" + p.stderr)
    check(not os.path.exists(os.path.join(out, "holdout.json")),
          "the older holdout.json was left beside the new dataset and truth")
    check("removed the older" in p.stdout and "holdout.json" in p.stdout,
          "the closing line does not name the removed file:\n" + p.stdout)
    check(not leftovers(out), "left behind: %s" % leftovers(out))


CASES = {n[5:]: f for n, f in globals().items() if n.startswith("case_")}
CASES.update({n: sweep_case(n) for n in SWEEPS})


if __name__ == "__main__":
    sys.exit(base.main(CASES, Env, Skip, SKIP))
